"""Roofline note for the element loops: measured throughput of the Taichi element kernels
(energy, gradient, 12×12 Hessian) against this machine's memory bandwidth (numpy copy).

    python benchmarks/roofline.py [--quick] [--json PATH] [--taichi-threads N]

Bytes per element are the compulsory traffic of each kernel: reads of the 4 vertex positions
(4·3·8 B, gathered), the connectivity (16 B), B = ∂F/∂x (4·3·8 B), volume and two Lamé
parameters (24 B), plus the writes (energy 8 B, gradient 12·8 B, Hessian 144·8 B). Flops are
counted from the kernels' arithmetic (F = Σ x Bᵀ: 72; neo-Hookean P: ~60; ∂P/∂F: ~250; the
12×12 product Bᵀ D B written as 12 · (9·3 + 12·3) multiply-adds: ~1500).
"""
import sys

sys.path.insert(0, __import__("os").path.dirname(__file__))
from _fem_common import add_thread_arguments, apply_thread_settings  # noqa: E402

THREADS = apply_thread_settings()

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from _fem_common import cantilever_scene, load_average  # noqa: E402

BYTES_IN = 4 * 3 * 8 + 16 + 4 * 3 * 8 + 24
KERNELS = {  # name: (bytes written per element, flops per element)
    "energy": (8, 72 + 60),
    "gradient": (12 * 8, 72 + 60 + 12 * 3 * 2),
    "hessian": (144 * 8, 72 + 250 + 12 * (9 * 3 + 12 * 3) * 2),
}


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
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", metavar="PATH")
    add_thread_arguments(parser)
    args = parser.parse_args()
    import softsim
    softsim.init(num_threads=THREADS["taichi_cpu_max_num_threads"])
    cells = (84, 10, 10) if args.quick else (116, 12, 12)
    scene = cantilever_scene(cells)
    body = scene.body
    x = body.positions
    x[:, 2] -= 0.01 * (x[:, 0] / 0.1) ** 2  # a bent state
    body.positions = x
    k = body._kernels
    args_ = (body.x, body.tets, body.B, body.vol, body.mu, body.lam)
    import taichi as ti
    calls = {"energy": lambda: (k["energy"](*args_, body.elem_energy), ti.sync()),
             "gradient": lambda: (k["gradient"](*args_, body.elem_grad), ti.sync()),
             "hessian": lambda: (k["hessian"](*args_, body.elem_hess), ti.sync())}
    for fn in calls.values():
        fn()  # compile / warm
    bw = copy_bandwidth(200_000_000 if args.quick else 400_000_000)
    m = body.n_tets
    print(f"threads: {THREADS}, load average {load_average():.2f}")
    print(f"memory bandwidth (numpy copy, read+write): {bw / 1e9:.2f} GB/s")
    print(f"\nelement kernels on {m} tets (float64); 'ms' includes the kernel launch (ti.sync after each call)")
    print(f"{'kernel':9} {'ms':>8} {'Melem/s':>8} {'B/elem':>7} {'GB/s':>7} {'% of copy BW':>12} {'GFLOP/s':>8} "
          f"{'flop/B':>7}")
    rows = []
    for name, fn in calls.items():
        t = best_time(fn, 5 if args.quick else 10)
        written, flops = KERNELS[name]
        nbytes = BYTES_IN + written
        row = dict(kernel=name, tets=m, ms=1e3 * t, melem_per_s=m / t / 1e6, bytes_per_elem=nbytes,
                   gb_per_s=m * nbytes / t / 1e9, fraction_of_bandwidth=m * nbytes / t / bw,
                   gflop_per_s=m * flops / t / 1e9, intensity=flops / nbytes)
        rows.append(row)
        print(f"{name:9} {row['ms']:>8.2f} {row['melem_per_s']:>8.2f} {nbytes:>7} {row['gb_per_s']:>7.2f} "
              f"{100 * row['fraction_of_bandwidth']:>11.0f}% {row['gflop_per_s']:>8.2f} {row['intensity']:>7.2f}")
    print("\nA kernel at ~100 % of the copy bandwidth is memory bound; far below it with a high flop/B it is "
          "compute (or latency) bound.")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"threads": THREADS, "copy_bandwidth_gb_s": bw / 1e9, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
