"""Settling a static solve that starts out of contact (IPC's static friction start).

A body that nothing holds (no fixed region, no constraint, no spring: its external force does
not change when it is translated) and that touches nothing within the barrier's reach d̂ has no
equilibrium where it is: Newton's Hessian is singular along its rigid motion and friction, lagged
at a start without contact, carries nothing. :func:`settle_and_solve` makes such a solve settle:

1. **Approach**: the body moves rigidly along the net external force F until it is within d̂ of
   an obstacle (planes in closed form, to d̂/2; mesh obstacles by the contact term's CCD,
   :meth:`~softsim.contact.barrier.Contact.max_step`, repeated until a pair is within d̂).
   Nothing in the way: :class:`NoStaticEquilibriumError` (the body is not held and touches
   nothing in the direction of its load).
2. **Normal contact, tangential motion held**: the problem is solved with every friction pair
   lagged at a *holding* bound ``|F|`` (a stiff smoothed spring that sticks whatever the load),
   so the normal forces settle to the load's.
3. **Coulomb check**: friction in equilibrium must carry the tangential load, |Σ f_friction|;
   it can carry at most Σ μλ with the normal forces λ found in 2. More is needed: the body
   slides, :class:`NoStaticEquilibriumError` saying so.
4. **Lagged friction**: λ and the tangent bases lagged at the last solution, the slip measured
   from where the body arrived in 1 (:meth:`Friction.hold_reference`), solved again until the
   lagged bounds change by less than ``LAG_TOLERANCE`` (IPC's lagged iterations).
"""
import numpy as np

from ..errors import SolverDivergedError

LAG_TOLERANCE = 1e-3     #: relative change of the lagged bounds μλ at which step 4 stops
MAX_LAGGED_SOLVES = 8    #: most solves of step 4
APPROACH_GAP = 0.5       #: a plane's gap after the approach, in units of d̂
MAX_APPROACH_MOVES = 60  #: most CCD moves of the approach to a mesh obstacle


class NoStaticEquilibriumError(SolverDivergedError):
    """A static solve has no equilibrium: a free body that touches nothing along its load, or
    whose tangential load exceeds what friction can carry (it slides)."""


def _is_contact(term):   # a Contact (by its hook: the barrier module calls this one)
    return hasattr(term, "settle_static_solve")


def _is_friction(term):   # a Friction (its holding bound)
    return hasattr(term, "holding_bound") and hasattr(term, "hold_reference")


def contact_terms(scene):
    """The scene's contact barrier terms (:class:`~softsim.contact.Contact`) in effect."""
    return [t for t in scene.energy_terms() if _is_contact(t)]


def friction_terms(scene):
    """The scene's friction terms (:class:`~softsim.contact.Friction`) in effect."""
    return [t for t in scene.energy_terms() if _is_friction(t)]


def check_start(scene, where=""):
    """Raise the contact terms' :class:`~softsim.contact.barrier.IntersectionError` at once when
    the start positions are on or behind an obstacle (before any load stepping)."""
    for c in contact_terms(scene):
        c.check_valid(scene.positions, where)


def external_force(scene, x):
    """Σ of the forces of every energy term but contact and friction on the body at x, (n, 3) N."""
    f = np.zeros(x.size)
    for t in scene.energy_terms():
        if _is_contact(t) or _is_friction(t):
            continue
        dofs, g = t.gradient(x)
        np.subtract.at(f, dofs, g)
    return f.reshape(-1, 3)


def _held(scene, x, force):
    """Whether something holds the body: a fixed region, a constraint, or a term whose force
    changes when the body is translated (a spring)."""
    if scene.fixed_regions() or scene.constraints():
        return True
    lo, hi = x.min(axis=0), x.max(axis=0)
    delta = 1e-3 * float(np.linalg.norm(hi - lo))
    scale = float(np.abs(force).sum())
    for e in np.eye(3):
        change = external_force(scene, x + delta * e) - force
        if float(np.abs(change).sum()) > 1e-9 * max(scale, 1e-300):
            return True
    return False


def needs_settling(scene):
    """The net external force (3,) N where the scene's body is free and out of contact (the
    case :func:`settle_and_solve` handles), else None."""
    contacts = contact_terms(scene)
    if not contacts:
        return None
    x = scene.positions
    if any(c.minimum_distance(x) < c.activation_distance for c in contacts):
        return None
    force = external_force(scene, x)
    net = force.sum(axis=0)
    if not np.linalg.norm(net) > 0 or _held(scene, x, force):
        return None
    return net


def approach(scene, net, where=""):
    """Move the body rigidly along ``net`` until it is within d̂ of an obstacle (step 1); returns
    the distance moved, m."""
    d = net / np.linalg.norm(net)
    x = scene.positions.copy()
    contacts = contact_terms(scene)
    moved = 0.0
    for _ in range(MAX_APPROACH_MOVES):
        # planes: the exact travel to a gap of APPROACH_GAP d̂
        travel = np.inf
        for c in contacts:
            xs = x[c.surface.vertices]
            for p in c.planes:
                a = -float(d @ p.normal)
                if a > 0:
                    travel = min(travel, (float(p.signed_distances(xs).min()) - APPROACH_GAP * c.activation_distance) / a)
        points = [x] + [o.vertices for c in contacts for o in c.meshes]
        allp = np.vstack(points)
        reach = 2.0 * float(np.linalg.norm(allp.max(axis=0) - allp.min(axis=0)))
        length = travel if np.isfinite(travel) else reach
        length = max(length, 0.0)
        dx = np.broadcast_to(length * d, x.shape).copy()
        alpha = min([c.max_step(x, dx) for c in contacts if c.meshes] or [1.0])
        if not np.isfinite(travel) and alpha >= 1.0:
            raise NoStaticEquilibriumError(
                f"{where}no static equilibrium: the body is not held and touches nothing in the direction of "
                f"its load ({np.linalg.norm(net):.3g} N along ({d[0]:.3g}, {d[1]:.3g}, {d[2]:.3g})); "
                f"fix a region or place an obstacle below it")
        x = x + alpha * dx
        moved += alpha * length
        if any(c.minimum_distance(x) < c.activation_distance for c in contacts):
            scene.body.positions = x
            return moved
    raise NoStaticEquilibriumError(f"{where}the body did not reach an obstacle in {MAX_APPROACH_MOVES} "
                                   f"collision-free moves along its load")


def settled_solve(scene, solve, where=""):
    """The static solve ``solve()`` (Newton with load stepping, no commit) of a scene with
    contact: a start on or behind an obstacle raised at once (:func:`check_start`), a free body
    out of contact settled first (:func:`settle_and_solve`), any other start solved as it is."""
    check_start(scene, where)
    net = needs_settling(scene)
    if net is None:
        return solve()
    start = scene.snapshot()
    try:
        return settle_and_solve(scene, solve, net, where)
    except NoStaticEquilibriumError:
        scene.restore(start)     # the body back where it was: nothing settled
        raise


def settle_and_solve(scene, solve, net, where=""):
    """Steps 1–4 of the module docstring; ``solve()`` is one static solve without commit (Newton
    with load stepping). Returns the last solve's result."""
    approach(scene, net, where)
    frictions = friction_terms(scene)
    if not frictions:
        return solve()
    arrived = scene.positions.copy()
    hold = float(np.linalg.norm(net))
    for f in frictions:
        f.holding_bound = hold
    try:
        held = solve()
    finally:
        for f in frictions:
            f.holding_bound = None
    x = scene.positions
    needed = np.linalg.norm(sum(f.friction_forces(x).sum(axis=0) for f in frictions))
    limit = sum(f.bound_total(x) for f in frictions)
    if needed > limit * (1.0 + 1e-6):
        raise NoStaticEquilibriumError(
            f"{where}no static equilibrium: friction must carry {needed:.4g} N along the contact but holds at "
            f"most μN = {limit:.4g} N, so the body slides (raise μ, or hold the body)", held.residual_history)
    for f in frictions:
        f.hold_reference(arrived)
    try:
        result = held
        for k in range(MAX_LAGGED_SOLVES):
            r = solve()
            result = _combined(result, r)
            if max(f.lag_change(scene.positions) for f in frictions) < LAG_TOLERANCE:
                break
    finally:
        for f in frictions:
            f.release_reference()
    return result


def _combined(a, b):
    """b with a's iteration counts added."""
    for name in ("iterations", "projected_iterations", "factorizations", "reused_factorizations",
                 "relaxed_steps", "watchdog_returns", "load_steps"):
        setattr(b, name, getattr(a, name) + getattr(b, name))
    b.residual_history = list(a.residual_history) + list(b.residual_history)
    return b
