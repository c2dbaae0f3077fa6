"""Backtracking line search on the l1 merit function of the constrained problem.

φ(x) = Φ(x) + Σ_i ν_i |c_i(x)| over the active constraints with ν_i = 2|T_i| (> |T_i|), for which
the Newton step is a descent direction when K is SPD: Dφ = g·dx − Σ ν_i |c_i| < 0. The step
starts at the largest fraction every term admits (``max_step``, at most 1), is halved until the
trial point is valid for every term (``is_valid``: no inverted element, ...) and satisfies
Armijo's condition φ(α) ≤ φ(0) + 1e-4 α Dφ — or, near the solution (relative residual below
1e-4, where Newton converges quadratically and energy differences drown in round-off) or where
the predicted decrease is below the round-off of the energy itself, reduces the residual.

A trial point that fails that test while constraints are active is first moved by the step's
second-order correction (``second_order_correction``, on by default): a Newton step meets a
curved constraint (a cable's length) to first order only, and along a long step its second-order
drift, priced by ν|c|, can exceed the energy the step gains (the Maratos effect: on the walking
friction-leg inchworm every step of a re-lagged pull was cut to 1/256 and the solve failed in 12
iterations). The corrected point is taken if every term admits the whole corrected step, it is
valid and it passes the same test.

A *relaxed* search (``search(..., relaxed=True)``) accepts the first valid trial point with a
finite energy along a descent direction without that test: the watchdog of
:class:`~softsim.solver.newton.Newton` (``watchdog_steps``) takes such full steps and goes back
when they do not pay off.
"""
from dataclasses import dataclass

import numpy as np

from ..errors import SolverDivergedError


@dataclass
class Trial:
    """An accepted point: displacements u and positions x (n, 3) m, multipliers T (N for cables),
    objective (J), gradient (N), force norms (N), constraint values and Jacobians, residual."""
    u: np.ndarray
    x: np.ndarray
    T: np.ndarray
    energy: float
    g: np.ndarray
    f_int: float
    f_ext: float
    vals: np.ndarray
    jacs: list
    r: np.ndarray
    rel: float
    cviol: float
    #: the l1 merit at this point (weights of the step that found it), J
    merit: float = float("nan")
    #: whether it met the search's acceptance test (False: a relaxed step, see ``search``)
    sufficient: bool = True


class BacktrackingLineSearch:
    """Parameters
    ----------
    max_backtracks : int
        Trial points before the search fails (:class:`~softsim.errors.SolverDivergedError`).
    second_order_correction : bool
        Try a rejected trial point's second-order correction (see the module docstring).
    """

    def __init__(self, max_backtracks=20, second_order_correction=True):
        self.max_backtracks = int(max_backtracks)
        self.second_order_correction = bool(second_order_correction)

    @staticmethod
    def _corrected(problem, x, u, ut, alpha, dx3, Tt, vt, active, w, wanted):
        """The trial point ut moved by the step's second-order correction
        (:meth:`Problem.second_order_correction <softsim.solver.problem.Problem.second_order_correction>`)
        if that point is admissible (every term admits the whole corrected step from x, it is
        valid) and its merit is at most ``wanted``; else None."""
        d = problem.second_order_correction(vt, active)
        if d is None:
            return None
        d3 = d.reshape(-1, 3)
        if problem.max_step(x, alpha * dx3 + d3) < 1.0:
            return None
        uc = problem.trial(ut, 1.0, d3)
        ec, gc, f_int, f_ext, xc = problem.evaluate(uc)
        if not (np.isfinite(ec) and problem.is_valid(xc)):
            return None
        vc, jc = problem.constraint_state(xc)
        merit = BacktrackingLineSearch.merit(ec, vc, w)
        if not merit <= wanted:
            return None
        rc, relc, cvc = problem.residual(gc, vc, jc, Tt, active, f_int, f_ext)
        return Trial(uc, xc, Tt, ec, gc, f_int, f_ext, vc, jc, rc, relc, cvc, merit, True)

    @staticmethod
    def weights(T_new, active) -> np.ndarray:
        """The l1 merit's weights ν_i = 2|T_i| on the active constraints (0 elsewhere)."""
        return active.astype(float) * (2.0 * np.abs(T_new) + 1e-300)

    @staticmethod
    def merit(energy, vals, weights) -> float:
        """φ = Φ + Σ ν_i |c_i|, J."""
        return float(energy) + float(np.sum(weights * np.abs(vals)))

    @staticmethod
    def slope(g, dx, vals, weights) -> float:
        """Dφ along dx: g·dx − Σ ν_i |c_i| (the KKT step makes J dx = −c), J."""
        return float(np.dot(g, dx)) - float(np.sum(weights * np.abs(vals)))

    def search(self, problem, u, x, T, dT, dx, T_new, energy, g, vals, active, rel, cviol, iteration, where,
               history, relaxed=False) -> Trial:
        """The accepted trial point along dx (multipliers along dT).

        ``relaxed``: along a descent direction (Dφ < 0), the first valid trial point with a
        finite energy is accepted without Armijo's condition (the watchdog's relaxed step, see
        :class:`~softsim.solver.newton.Newton`); its ``sufficient`` says whether it would have
        passed the test."""
        w = self.weights(T_new, active)
        merit0 = self.merit(energy, vals, w)
        dmerit = self.slope(g, dx, vals, w)
        dx3 = dx.reshape(-1, 3)
        alpha = min(1.0, problem.max_step(x, dx3))
        rejected = {}
        for _ in range(self.max_backtracks):
            ut = problem.trial(u, alpha, dx3)
            Tt = T + alpha * dT
            et, gt, f_int, f_ext, xt = problem.evaluate(ut)
            if np.isfinite(et):
                bad = [t for t in problem.terms if not t.is_valid(xt)]
                for t in bad:
                    rejected[id(t)] = (t, rejected.get(id(t), (t, 0))[1] + 1)
                if not bad:
                    vt, jt = problem.constraint_state(xt)
                    rt, relt, cvt = problem.residual(gt, vt, jt, Tt, active, f_int, f_ext)
                    merit = self.merit(et, vt, w)
                    roundoff = -alpha * dmerit <= 1e-10 * max(abs(merit0), abs(merit))
                    sufficient = merit <= merit0 + 1e-4 * alpha * dmerit or (
                        (max(rel, cviol) < 1e-4 or roundoff) and max(relt, cvt) < max(rel, cviol))
                    if not sufficient and self.second_order_correction and not relaxed:
                        corrected = self._corrected(problem, x, u, ut, alpha, dx3, Tt, vt, active, w,
                                                    merit0 + 1e-4 * alpha * dmerit)
                        if corrected is not None:
                            return corrected
                    if sufficient or (relaxed and dmerit < 0):
                        return Trial(ut, xt, Tt, et, gt, f_int, f_ext, vt, jt, rt, relt, cvt, merit, sufficient)
            alpha *= 0.5
        problem.restore(u)
        why = "".join(t.explain_invalid(n, self.max_backtracks) for t, n in rejected.values())
        raise SolverDivergedError(f"{where}line search failed at Newton iteration {iteration} "
                                  f"(relative residual {rel:.3e}){why}", history)
