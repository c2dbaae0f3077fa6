"""The sensitivity of a solved static equilibrium by the implicit function theorem.

At a static equilibrium the free-dof residual and the held actuators' constraints vanish,

    r(x, T; p) = g(x; p) + Jᵀ(x) T = 0,        c(x; p) = 0,

with g the gradient of the scene's potential (elasticity, gravity, contact, friction, the
force-driven actuators' σ f (m − m_e)), J the Jacobian of the held constraints (σ ∇m of every
actuator held in its constraint mode), T their multipliers (the forces). Differentiating with
respect to inputs p,

    [ K  Jᵀ ] [ ∂x/∂p ]     [ ∂g/∂p ]
    [ J  0  ] [ ∂T/∂p ] = − [ ∂c/∂p ],        K = Σ_t ∇²E_t + Σ_i T_i ∇²c_i,

solved by the Schur complement as Newton's KKT step is: Y = K⁻¹ Jᵀ, U = −K⁻¹ ∂g/∂p,
(J Y) ∂T/∂p = J U + ∂c/∂p, ∂x/∂p = U − Y ∂T/∂p; one multi-right-hand-side solve with K
(:class:`~.kkt.EquilibriumKKT` on :class:`~.system.EquilibriumSystem`: the last Newton
factorisation refined, or a fresh one). ``mode="adjoint"``: the same Jacobian from one solve per
output row (:meth:`~.kkt.EquilibriumKKT.adjoint`).
Right-hand sides: a force input f of an actuator adds ∂g/∂f = σ ∇m (the actuator is *driven*:
no constraint row); a stroke input s holds it (c = σ (m − m₀) + s, ∂c/∂s = 1); a material input
θ adds ∂g/∂θ (:mod:`.material`). An actuator not named in the inputs keeps its mode: held where
its constraint is active, driven at its force otherwise (a slack cable: at zero force).

What is exact: the derivative of the equilibrium of the potential the solver minimised, with every
term's Hessian (contact barriers included). Friction is *lagged* (its normal forces and tangent
bases are fixed at the start of a solve): the derivative holds those lagged quantities fixed, i.e.
it is the derivative of a re-solve started from the same state (what a finite-difference
re-solve from that state measures), not of the fixed point of the lag. The active set (which
cables are taut, which contacts are within the barrier's reach) is held fixed: the derivative is
one-sided where an input sits on a switch.
"""
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from ..actuators.base import ActuatorConstraint, ScalarActuator
from ..errors import SolverDivergedError
from .material import material_gradient
from .quantities import ActuatorInput, ActuatorOutput, MaterialInput, PointsOutput, as_input, as_output
from .kkt import EquilibriumKKT
from .system import EquilibriumSystem

EQUILIBRIUM_TOLERANCE = 1e-6   # the relative residual above which the state is not a solved equilibrium


@dataclass
class Sensitivity:
    """The Jacobian of outputs with respect to inputs at one equilibrium.

    Attributes
    ----------
    jacobian : (n_outputs, n_inputs) ndarray
        ∂(output row)/∂(input column), SI units (m/N, m/m, N/m, m/Pa, ...).
    values : (n_outputs,) ndarray
        The outputs at the equilibrium.
    inputs, outputs : list
        The input and output descriptors (:mod:`.quantities`), in column and row-block order.
    row_labels, column_labels : list of str
    rows : dict
        Output descriptor index -> slice of its rows.
    positions_jacobian : (3 n, n_inputs) ndarray
        ∂x/∂p over all dofs (zero on fixed ones), when asked for (``full=True``).
    how : str
        ``"reused"`` (the last Newton factorisation, refined), ``"fresh"`` or ``"none"``.
    sweeps : int
        Refinement sweeps where reused.
    time : dict
        Seconds spent: ``assembly`` (K), ``solve``, ``total``.
    residual : float
        The equilibrium's relative residual.
    """

    jacobian: np.ndarray
    values: np.ndarray
    inputs: list
    outputs: list
    row_labels: list
    column_labels: list
    rows: dict
    how: str
    sweeps: int
    time: dict = field(default_factory=dict)
    residual: float = 0.0
    positions_jacobian: np.ndarray = None

    def block(self, output) -> np.ndarray:
        """The rows of one output descriptor (by object or index)."""
        i = output if isinstance(output, int) else next(k for k, o in enumerate(self.outputs) if o is output)
        return self.jacobian[self.rows[i]]


def _actuators(scene):
    return [c for c in scene.components if isinstance(c, ScalarActuator)]


def _output_maps(outputs, x, roles, held_row, n_dofs, k, m):
    """The outputs' derivatives y = A ∂x/∂p + B ∂T/∂p + D: A (o, 3 n) sparse, B (o, k), D (o, m)."""
    A, B, D = [], [], []
    for out in outputs:
        b, dd = np.zeros((out.size, k)), np.zeros((out.size, m))
        if isinstance(out, PointsOutput):
            a = sparse.csr_matrix(out.points.jacobian())
        else:
            act = out.actuator
            row = np.zeros((1, n_dofs))
            if out.kind == "stroke":
                d, v = act.measure_gradient(x)
                np.add.at(row[0], d, -act.sign * v)
            else:
                role = roles.get(id(act))
                if role is not None and role[0] == "force":
                    dd[0, role[1]] = 1.0
                elif id(act) in held_row:
                    b[0, held_row[id(act)]] = 1.0
            a = sparse.csr_matrix(row)
        A.append(a)
        B.append(b)
        D.append(dd)
    if not outputs:
        return sparse.csr_matrix((0, n_dofs)), np.zeros((0, k)), np.zeros((0, m))
    return sparse.vstack(A).tocsr(), np.vstack(B), np.vstack(D)


def equilibrium_sensitivity(scene, inputs, outputs, reuse=True, full=False, check=True, newton=None,
                            tolerance=1e-11, mode="forward") -> Sensitivity:
    """The derivatives of ``outputs`` with respect to ``inputs`` at the scene's current static
    equilibrium (see the module docstring).

    Parameters
    ----------
    scene : Scene
        Solved (``scene.solve_static()``) at the current settings.
    inputs : sequence
        :class:`~.quantities.ActuatorInput` (or ``(actuator, "force" | "stroke")``),
        :class:`~.quantities.MaterialInput` (or ``(region, "youngs_modulus" | "poisson_ratio")``).
    outputs : sequence
        :class:`~.quantities.PointsOutput` (or :class:`~softsim.embedding.EmbeddedPoints`),
        :class:`~.quantities.ActuatorOutput` (or ``(actuator, "force" | "stroke")``).
    reuse : bool
        Solve with the last Newton factorisation where the static solver kept it
        (:func:`~.system.keep_last_factorization`), refined; a fresh factorisation otherwise.
    full : bool
        Also return ∂x/∂p over all dofs (``positions_jacobian``).
    check : bool
        Raise :class:`~softsim.errors.SolverDivergedError` if the state is not an equilibrium.
    tolerance : float
        Relative residual of the refined solves with a reused factorisation (default 1e-11: the
        derivative to round-off; a linearisation that is only a step's model, as the inverse
        solver's, needs far less).
    newton : Newton, optional
        The solver whose problem was solved (default the scene's static solver;
        :func:`~.dynamics.step_sensitivity` passes an integrator's).
    mode : {"forward", "adjoint"}
        ``"forward"``: one solve per input column (and the held constraints'); ``"adjoint"``: one
        per output row (:meth:`~.kkt.EquilibriumKKT.adjoint`), the cheaper one when the outputs
        are fewer than the inputs. Same Jacobian; ``full`` needs ``"forward"``.

    Returns
    -------
    Sensitivity
    """
    t0 = time.perf_counter()
    if mode not in ("forward", "adjoint"):
        raise ValueError(f"equilibrium_sensitivity: mode must be 'forward' or 'adjoint', got {mode!r}")
    if full and mode != "forward":
        raise ValueError("equilibrium_sensitivity: full=True (∂x/∂p over all dofs) needs mode='forward'")
    inputs = [as_input(i) for i in inputs]
    outputs = [as_output(o) for o in outputs]
    actuators = _actuators(scene)
    roles = {}
    for i, item in enumerate(inputs):
        if isinstance(item, ActuatorInput):
            if not any(item.actuator is a for a in actuators):
                raise ValueError(f"input {item.label}: the actuator is not a component of this scene")
            if id(item.actuator) in roles:
                raise ValueError(f"actuator {item.actuator.name!r} appears twice among the inputs")
            roles[id(item.actuator)] = (item.kind, i)
    system = EquilibriumSystem(scene, reuse=reuse, newton=newton, tolerance=tolerance)
    p, x, free = system.problem, system.x, system.free
    n_dofs = scene.body.n_dofs

    # the held constraints: active ones of the problem not driven by a force input, plus the
    # constraints of stroke inputs whose actuator is in its force mode
    held = []   # (actuator or None, constraint)
    for c, act in zip(p.constraints, system.active):
        owner = c.actuator if isinstance(c, ActuatorConstraint) else None
        role = roles.get(id(owner)) if owner is not None else None
        if role is not None and role[0] == "force":
            continue
        if act:
            held.append((owner, c))
    in_problem = {id(c) for c in p.constraints}
    for a in actuators:
        role = roles.get(id(a))
        if role is not None and role[0] == "stroke" and id(a._constraint) not in in_problem:
            held.append((a, a._constraint))
    k, m = len(held), len(inputs)
    J = np.zeros((k, n_dofs))
    for r, (_, c) in enumerate(held):
        d, v = c.jacobian(x)
        np.add.at(J[r], d, v)
    G = np.zeros((n_dofs, m))      # ∂g/∂p
    C = np.zeros((k, m))           # ∂c/∂p
    held_row = {id(a): r for r, (a, _) in enumerate(held) if a is not None}
    for j, item in enumerate(inputs):
        if isinstance(item, MaterialInput):
            G[:, j] = material_gradient(scene.body, item.region, item.parameter)
        elif item.kind == "force":
            a = item.actuator
            d, v = a.measure_gradient(x)
            np.add.at(G[:, j], d, a.sign * v)
        else:   # a stroke: its row's ∂c/∂s = 1 (a slack cable held by nothing: zero column)
            r = held_row.get(id(item.actuator))
            if r is not None:
                C[r, j] = 1.0
    residual = 0.0
    if check:   # the solver's own KKT residual: every active constraint of the problem, its multiplier
        g, f_int, f_ext = system.gradient()
        rvec = g.copy()
        f_c = 0.0
        for c, T, act in zip(p.constraints, system.multipliers, system.active):
            if act:
                d, v = c.jacobian(x)
                np.add.at(rvec, d, T * v)
                f_c += abs(T) * float(np.linalg.norm(v))
        scale = max(f_int, f_ext, f_c, p.force_floor)   # the static solver's force scale
        residual = float(np.linalg.norm(rvec[free])) / scale
        if residual > EQUILIBRIUM_TOLERANCE:
            raise SolverDivergedError(f"equilibrium_sensitivity: the scene is not at a solved equilibrium "
                                      f"(relative residual {residual:.2e} > {EQUILIBRIUM_TOLERANCE:.0e}); "
                                      "call scene.solve_static() after changing its settings")
    kkt = EquilibriumKKT(system, J)
    A, B, D = _output_maps(outputs, x, roles, held_row, n_dofs, k, m)
    if mode == "forward":
        dx, dT = kkt.solve(G, C)
        jacobian = A @ dx + B @ dT + D
    else:   # one solve per output row: ∂y/∂p = −(Λ_xᵀ G + Λ_Tᵀ C) + D
        lam_x, lam_T = kkt.adjoint(A, B)
        jacobian = -(lam_x.T @ G + lam_T.T @ C) + D
        dx = None
    values, labels, rows, start = [], [], {}, 0
    for i, out in enumerate(outputs):
        values.append(out.values(x))
        labels += out.labels
        rows[i] = slice(start, start + out.size)
        start += out.size
    total = time.perf_counter() - t0
    return Sensitivity(
        jacobian=np.asarray(jacobian).reshape(start, m),
        values=np.concatenate(values) if values else np.zeros(0),
        inputs=inputs, outputs=outputs, row_labels=labels,
        column_labels=[i.label for i in inputs], rows=rows, how=system.how or "none", sweeps=system.sweeps,
        time={"assembly": system.assembly_time, "solve": system.solve_time, "total": total},
        residual=residual, positions_jacobian=dx if full else None)
