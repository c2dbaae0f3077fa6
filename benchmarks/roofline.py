"""Roofline note for the element loops: measured throughput of the Taichi element kernels
(energy, gradient, 12×12 Hessian) against this machine's memory bandwidth (numpy copy).

    python benchmarks/roofline.py [--smoke | --quick] [--json PATH] [--taichi-threads N]

Sizes: full 100k tets, ``--quick`` 50k, ``--smoke`` 288 (a few seconds; the numbers then only
prove the script runs). Bytes per element are the compulsory traffic of each kernel (float64):
reads of the 4 vertex displacements (4·3·8 B, gathered; the kernels work on u = x − X), the
connectivity (16 B), B = ∂F/∂x (4·3·8 B), volume and two Lamé parameters (24 B), plus the writes
(energy 8 B, gradient 12·8 B, Hessian 144·8 B). Flops are counted from the kernels' arithmetic
(F = I + Σ u Bᵀ: 72; neo-Hookean P: ~60; ∂P/∂F: ~250; the
12×12 product Bᵀ D B written as 12 · (9·3 + 12·3) multiply-adds: ~1500).
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _common import add_mode_arguments, mode_of, write_json  # noqa: E402
from _fem_common import add_thread_arguments, apply_thread_settings  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _fem_common import cantilever_scene, load_average  # noqa: E402

KERNELS = {  # name: (floats written per element, flops per element)
    "energy": (1, 72 + 60),
    "gradient": (12, 72 + 60 + 12 * 3 * 2),
    "hessian": (144, 72 + 250 + 12 * (9 * 3 + 12 * 3) * 2),
}


def bytes_read(itemsize):
    """Compulsory reads per element: 4 displacements, B (4×3), volume, μ, λ, plus 4 int32 indices."""
    return (4 * 3 + 4 * 3 + 3) * itemsize + 16


def best_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def copy_bandwidth(n_bytes=400_000_000, repeats=5):
    a = np.ones(n_bytes // 8)
    b = np.empty_like(a)
    t = best_time(lambda: np.copyto(b, a), repeats)
    return 2 * a.nbytes / t  # read + write


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_mode_arguments(parser, quick_help="50k tets, 5 repeats", smoke_help="288 tets, 1 repeat, a few seconds")
    add_thread_arguments(parser)
    args = parser.parse_args()
    mode = mode_of(args)
    import softsim
    softsim.init(num_threads=THREADS["taichi_cpu_max_num_threads"])
    cells = {"smoke": (12, 2, 2), "quick": (84, 10, 10), "full": (116, 12, 12)}[mode]
    repeats = {"smoke": 1, "quick": 5, "full": 10}[mode]
    scene = cantilever_scene(cells)
    body = scene.body
    x = body.positions
    x[:, 2] -= 0.01 * (x[:, 0] / 0.1) ** 2  # a bent state
    body.positions = x
    element = body.element
    k = element.kernels
    args_ = (body.u, element.tets, *element.geometry, body.mu, body.lam)
    import taichi as ti
    calls = {"energy": lambda: (k["energy"](*args_, element.elem_energy), ti.sync()),
             "gradient": lambda: (k["gradient"](*args_, element.elem_grad), ti.sync()),
             "hessian": lambda: (k["hessian"](*args_, element.elem_hess), ti.sync())}
    for fn in calls.values():
        fn()  # compile / warm
    bw = copy_bandwidth({"smoke": 16_000_000, "quick": 200_000_000, "full": 400_000_000}[mode],
                        repeats=1 if mode == "smoke" else 5)
    m = body.n_tets
    print(f"threads: {THREADS}, load average {load_average():.2f}")
    print(f"memory bandwidth (numpy copy, read+write): {bw / 1e9:.2f} GB/s")
    itemsize = np.dtype(body.dtype).itemsize
    print(f"\nelement kernels on {m} tets ({np.dtype(body.dtype).name}); 'ms' includes the kernel launch "
          f"(ti.sync after each call)")
    print(f"{'kernel':9} {'ms':>8} {'Melem/s':>8} {'B/elem':>7} {'GB/s':>7} {'% of copy BW':>12} {'GFLOP/s':>8} "
          f"{'flop/B':>7}")
    rows = []
    for name, fn in calls.items():
        t = best_time(fn, repeats)
        written, flops = KERNELS[name]
        nbytes = bytes_read(itemsize) + written * itemsize
        row = dict(kernel=name, tets=m, dtype=np.dtype(body.dtype).name, ms=1e3 * t, melem_per_s=m / t / 1e6,
                   bytes_per_elem=nbytes,
                   gb_per_s=m * nbytes / t / 1e9, fraction_of_bandwidth=m * nbytes / t / bw,
                   gflop_per_s=m * flops / t / 1e9, intensity=flops / nbytes)
        rows.append(row)
        print(f"{name:9} {row['ms']:>8.2f} {row['melem_per_s']:>8.2f} {nbytes:>7} {row['gb_per_s']:>7.2f} "
              f"{100 * row['fraction_of_bandwidth']:>11.0f}% {row['gflop_per_s']:>8.2f} {row['intensity']:>7.2f}")
    print("\nA kernel at ~100 % of the copy bandwidth is memory bound; far below it with a high flop/B it is "
          "compute (or latency) bound.")
    write_json(args.json, "roofline", mode, rows, threads=THREADS, copy_bandwidth_gb_s=bw / 1e9)


if __name__ == "__main__":
    main()
