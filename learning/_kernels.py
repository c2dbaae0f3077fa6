"""Compiled serial recursion of the deterministic-learning law (Taichi, CPU).

Taichi is initialised here only if nobody (e.g. the simulator, through ``softsim.backend``) has
initialised it in this process already; all arrays are explicit float64/int32/int64 Taichi
ndarrays (NumPy arrays passed in place), so the kernel is independent of ``default_fp`` and keeps
no Taichi fields that a later ``ti.init`` could invalidate.

If Taichi was already initialised on a GPU, the kernel runs there, correctly but slowly (each
recursion is serial): a warning says so; ``backend="numpy"`` or a CPU Taichi avoids it.
"""

import numpy as np

_kernel_cache = {}

#: Spacing of the active iterations of the task loop (>= Taichi's largest CPU block, 1024).
TASK_STRIDE = 1024


def taichi_ready(num_threads: int | None = None):
    """Import Taichi and initialise it on the CPU unless already initialised; return the module."""
    import taichi as ti
    from taichi.lang import impl

    if impl.get_runtime().prog is None:
        kwargs = dict(arch=ti.cpu, log_level=ti.WARN, offline_cache=True)
        if num_threads:
            kwargs["cpu_max_num_threads"] = int(num_threads)
        ti.init(**kwargs)
    elif impl.current_cfg().arch not in (ti.x64, ti.arm64):
        import warnings
        warnings.warn(f"Taichi is initialised on {impl.current_cfg().arch}; the deterministic-"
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
