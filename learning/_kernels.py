"""Compiled serial recursion of the deterministic-learning law (Taichi, CPU).

The Taichi runtime belongs to :mod:`tiruntime`, the neutral package that the simulator
(:mod:`softsim.backend`) uses too: this module asks it for an initialised runtime
(:func:`tiruntime.ensure_initialized`: the settings in force, or the defaults, CPU and float64)
and never calls ``ti.init`` itself. All arrays are explicit float64/int32/int64 Taichi ndarrays
(NumPy arrays passed in place), so the kernel is independent of ``default_fp`` and keeps no
Taichi fields that a re-initialisation could invalidate.

If Taichi was initialised on a GPU, the kernel runs there, correctly but slowly (each recursion
is serial): a warning says so; ``backend="numpy"`` or a CPU Taichi avoids it.
"""

import numpy as np

_kernel_cache = {}

#: Spacing of the active iterations of the task loop (>= Taichi's largest CPU block, 1024).
TASK_STRIDE = 1024


def taichi_ready(num_threads: int | None = None):
    """The Taichi module, initialised through :mod:`tiruntime` (CPU by default).

    Parameters
    ----------
    num_threads : int, optional
        CPU threads, used if this call is the one that initialises Taichi (if it is already
        initialised with another thread count, :class:`tiruntime.RuntimeConflictError`).
    """
    import taichi as ti
    import tiruntime

    if num_threads:
        settings = tiruntime.init(num_threads=int(num_threads))
    else:
        settings = tiruntime.ensure_initialized()
    if settings["arch"] != "cpu":
        import warnings
        warnings.warn(f"Taichi is initialised on {settings['arch']}; the deterministic-"
                      "learning recursion is serial per trajectory and is fastest on the CPU",
                      RuntimeWarning, stacklevel=3)
    return ti


def _build_kernel(ti):
    f64, i32, i64 = ti.f64, ti.i32, ti.i64
    nd = ti.types.ndarray

    @ti.kernel
    def nlms_passes(indptr: nd(dtype=i32, ndim=1), indices: nd(dtype=i32, ndim=1),
                    values: nd(dtype=f64, ndim=1), row_gain: nd(dtype=f64, ndim=1),
                    targets: nd(dtype=f64, ndim=2), task_row0: nd(dtype=i32, ndim=1),
                    task_rows: nd(dtype=i32, ndim=1), task_col: nd(dtype=i32, ndim=1),
                    task_avg_start: nd(dtype=i32, ndim=1), W: nd(dtype=f64, ndim=3),
                    Wsum: nd(dtype=f64, ndim=3), ts: f64, passes: i32, p: ti.template()):
        # One independent, serial recursion per task (trajectory x block of state dimensions).
        # Weights are updated with plain assignments: `+=` on an array in a parallel loop would
        # compile to an atomic add.
        # Taichi's CPU range-for hands out blocks of >= 512 consecutive iterations, so a loop
        # over a handful of tasks would run on one thread: spread the tasks TASK_STRIDE apart.
        for slot in range(W.shape[0] * TASK_STRIDE):
          if slot % TASK_STRIDE == 0:
            task = slot // TASK_STRIDE
            K = task_rows[task]
            r0 = task_row0[task]
            c0 = task_col[task]
            T = passes * K
            t_avg = task_avg_start[task]
            n_avg = T - t_avg
            r = r0
            for t in range(T):
                if t == t_avg:  # weights before the window count for every averaged step
                    for j in range(W.shape[1]):
                        for d in ti.static(range(p)):
                            Wsum[task, j, d] = W[task, j, d] * ti.cast(n_avg, f64)
                a0 = indptr[r]
                a1 = indptr[r + 1]
                pred = ti.Vector([0.0] * p, dt=f64)
                for m in range(a0, a1):
                    j = indices[m]
                    v = values[m]
                    for d in ti.static(range(p)):
                        pred[d] += v * W[task, j, d]
                step = ti.Vector([0.0] * p, dt=f64)
                for d in ti.static(range(p)):
                    step[d] = -row_gain[r] * (ts * pred[d] - targets[r, c0 + d])
                if t < t_avg:
                    for m in range(a0, a1):
                        j = indices[m]
                        v = values[m]
                        for d in ti.static(range(p)):
                            W[task, j, d] = W[task, j, d] + step[d] * v
                else:
                    count = ti.cast(n_avg - (t - t_avg), f64)
                    for m in range(a0, a1):
                        j = indices[m]
                        v = values[m]
                        for d in ti.static(range(p)):
                            W[task, j, d] = W[task, j, d] + step[d] * v
                            Wsum[task, j, d] = Wsum[task, j, d] + step[d] * v * count
                r += 1
                if r == r0 + K:
                    r = r0

    return nlms_passes


def nlms_kernel():
    """The compiled kernel (built once per process)."""
    ti = taichi_ready()
    if "nlms" not in _kernel_cache:
        _kernel_cache["nlms"] = _build_kernel(ti)
    return _kernel_cache["nlms"]


def run_nlms(indptr, indices, values, row_gain, targets, task_row0, task_rows, task_col,
             task_avg_start, W, ts, passes, block):
    """Run the recursions in place on ``W`` (n_tasks, N, block); return the window sums."""
    limit = np.iinfo(np.int32).max
    if indices.size >= limit or int(passes) * int(np.max(task_rows)) >= limit:
        raise ValueError("too many activations or updates for 32-bit loop counters; split the data")
    kernel = nlms_kernel()
    Wsum = np.zeros_like(W)
    kernel(np.ascontiguousarray(indptr, np.int32), np.ascontiguousarray(indices, np.int32),
           np.ascontiguousarray(values, np.float64), np.ascontiguousarray(row_gain, np.float64),
           np.ascontiguousarray(targets, np.float64), np.ascontiguousarray(task_row0, np.int32),
           np.ascontiguousarray(task_rows, np.int32), np.ascontiguousarray(task_col, np.int32),
           np.ascontiguousarray(task_avg_start, np.int32), W, Wsum, float(ts), int(passes), block)
    return Wsum
