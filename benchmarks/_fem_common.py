"""Shared set-up of the FEM benchmarks: thread settings (applied before numpy/MKL load), the
cantilever scene, and per-phase timers around the Newton solver."""
import os
import sys


def apply_thread_settings(argv=None):
    """Read ``--mkl-threads N`` / ``--taichi-threads N`` / ``--blas-threads N`` from argv and set the
    environment before MKL/OpenBLAS load. Returns the settings as a dict."""
    argv = sys.argv if argv is None else argv

    def opt(name, default):
        if name in argv:
            return argv[argv.index(name) + 1]
        return default

    mkl = opt("--mkl-threads", os.environ.get("MKL_NUM_THREADS", "1"))
    blas = opt("--blas-threads", os.environ.get("OPENBLAS_NUM_THREADS", "1"))
    taichi = opt("--taichi-threads", os.environ.get("SOFTSIM_NUM_THREADS", str(os.cpu_count())))
    os.environ["MKL_NUM_THREADS"] = str(mkl)
    os.environ["OPENBLAS_NUM_THREADS"] = str(blas)
    os.environ["OMP_NUM_THREADS"] = str(blas)
    return {"MKL_NUM_THREADS": int(mkl), "OPENBLAS_NUM_THREADS": int(blas), "taichi_cpu_max_num_threads": int(taichi),
            "cpu_count": os.cpu_count()}


def add_thread_arguments(parser):
    parser.add_argument("--mkl-threads", type=int, help="MKL_NUM_THREADS (PARDISO), default 1")
    parser.add_argument("--blas-threads", type=int, help="OPENBLAS_NUM_THREADS (numpy), default 1")
    parser.add_argument("--taichi-threads", type=int, help="Taichi cpu_max_num_threads, default all cores")


def load_average():
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def cantilever_scene(cells, linear_solver="auto", youngs_modulus=5e6, poisson_ratio=0.3, density=1100.0,
                     length=0.1, side=0.01):
    import softsim
    from softsim.body import SoftBody
    from softsim.constraints import FixedBox
    from softsim.material import Material
    from softsim.scene import Scene
    mesh = softsim.box_mesh((0, -side / 2, -side / 2), (length, side / 2, side / 2), cells)
    body = SoftBody(mesh, Material(youngs_modulus, poisson_ratio, density))
    scene = Scene(body, gravity=(0, 0, -9.81), linear_solver=linear_solver)
    scene.clamp = scene.add(FixedBox((-1e-9, -1, -1), (1e-9, 1, 1)))
    return scene


class PhaseTimer:
    """Accumulates wall time of the Newton phases by wrapping the objects a Newton solver uses:
    ``assembly`` (element Hessian kernel, gather into CSR values, extra blocks, CSR matrix),
    ``factorization`` (linear.factorize), ``solve`` (Factorization.solve), ``evaluation``
    (energies and gradients, incl. line search)."""

    def __init__(self):
        import time
        self.clock = time.perf_counter
        self.t = {"assembly": 0.0, "factorization": 0.0, "solve": 0.0, "evaluation": 0.0}

    def reset(self):
        for k in self.t:
            self.t[k] = 0.0

    def wrap(self, obj, name, phase):
        fn = getattr(obj, name)
        timer = self

        def wrapped(*a, **k):
            t0 = timer.clock()
            try:
                out = fn(*a, **k)
            finally:
                timer.t[phase] += timer.clock() - t0
            return out

        setattr(obj, name, wrapped)

    def install(self, newton):
        from softsim.solver import assembly
        self.wrap(newton.body, "compute_element_hessians", "assembly")
        if not getattr(assembly.StiffnessAssembler.element_data, "_timed", False):
            orig = assembly.StiffnessAssembler.element_data
            timer = self

            def element_data(self_, *a, **k):
                t0 = timer.clock()
                try:
                    return orig(self_, *a, **k)
                finally:
                    timer.t["assembly"] += timer.clock() - t0
            element_data._timed = True
            assembly.StiffnessAssembler.element_data = element_data
        self.wrap(newton, "_add_blocks", "assembly")
        self.wrap(newton, "_energy_gradient", "evaluation")
        linear = newton.linear
        orig_factorize = linear.factorize
        timer = self

        def factorize(*a, **k):
            t0 = timer.clock()
            f = orig_factorize(*a, **k)
            timer.t["factorization"] += timer.clock() - t0
            if getattr(f, "solve", None) is not None:
                timer.wrap(f, "solve", "solve")
            return f

        linear.factorize = factorize


class NewtonPhaseTimer:
    """Wall time of the phases of one Newton solver, by wrapping that instance's objects (not
    classes: several solvers can be timed side by side): ``damping`` (a time integrator's
    stiffness-damping matrix at the start of each step), ``assembly`` (``problem.assemble``:
    Hessian kernels, gather into CSR values; or ``problem.hessian_operator``: the per-element
    stiffnesses of a matrix-free solve), ``factorization`` (``linear.factorize`` or
    ``factorize_operator``), ``solve``
    (``Factorization.solve``, incl. CG iterations), ``evaluation`` (``problem.evaluate``:
    energies and gradients, incl. the line search). Nested timed calls count once, in the
    outermost phase."""

    def __init__(self):
        import time
        self.clock = time.perf_counter
        self.t = {"damping": 0.0, "assembly": 0.0, "factorization": 0.0, "solve": 0.0, "evaluation": 0.0}
        self.installed = False
        self._depth = 0

    def wrap(self, obj, name, phase):
        fn = getattr(obj, name)
        timer = self

        def wrapped(*a, **k):
            if timer._depth:
                return fn(*a, **k)
            timer._depth += 1
            t0 = timer.clock()
            try:
                return fn(*a, **k)
            finally:
                timer.t[phase] += timer.clock() - t0
                timer._depth -= 1

        setattr(obj, name, wrapped)

    def install(self, newton, damping=None, linear=None):
        """Time ``newton``'s phases (``linear``: the linear solver to time, default ``newton.linear``;
        an integrator's per-step strategy's for a time step)."""
        if damping is not None:
            self.wrap(damping, "begin_solve", "damping")
        self.wrap(newton.problem, "assemble", "assembly")
        self.wrap(newton.problem, "evaluate", "evaluation")
        if hasattr(newton.problem, "hessian_operator"):   # matrix-free K: the element stiffnesses
            self.wrap(newton.problem, "hessian_operator", "assembly")
        linear = newton.linear if linear is None else linear
        timer = self
        timed = set()

        def timed_factorize(original):
            def factorize(*a, **k):
                if timer._depth:
                    return original(*a, **k)
                timer._depth += 1
                t0 = timer.clock()
                try:
                    f = original(*a, **k)
                finally:
                    timer.t["factorization"] += timer.clock() - t0
                    timer._depth -= 1
                if getattr(f, "solve", None) is not None and id(f) not in timed:
                    timed.add(id(f))
                    timer.wrap(f, "solve", "solve")
                return f
            return factorize

        linear.factorize = timed_factorize(linear.factorize)
        if hasattr(linear, "factorize_operator"):
            linear.factorize_operator = timed_factorize(linear.factorize_operator)
        self.installed = True
