"""How long ``softsim view`` takes to open a run: from the command's start to the first frame
served (the line it prints with the URL), and to the page's first full draw in headless Chromium
(SwiftShader software WebGL: a real GPU draws sooner).

    python benchmarks/bench_viewer_open.py [--smoke | --quick] [--json PATH] [--run-dir DIR]
        [--repeat N] [--screenshot PNG --frame K --field NAME --camera iso]

``--run-dir``: a run folder to open (e.g. ``softsim run scenes/finger.py --steps 100 --out DIR``);
without it, a synthetic bar of 100 frames (10 with ``--smoke``) written with meshio. ``--smoke``
measures the command only (no browser); the other modes also open the page in Chromium when it is
installed. ``--screenshot`` saves the drawn 3-D view (the software-rendering notice dismissed) at
frame ``--frame`` (negative: from the end) coloured by ``--field``, seen from ``--camera``.
"""
import argparse
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import add_mode_arguments, machine, mode_of, write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
URL = re.compile(r"serving (http://127\.0\.0\.1:\d+/) \(first frame ready ([\d.]+) s")


def synthetic_run(folder: Path, frames: int) -> Path:
    """A bar of tets bending over ``frames`` frames, in the run-folder contract's layout."""
    sys.path.insert(0, str(ROOT / "tests" / "softsim" / "viewer"))
    from conftest import write_run_folder
    write_run_folder(folder, frames=frames)
    return folder


def open_command(run_dir: Path, extra=()):
    """Start ``softsim view RUN_DIR``; returns (process, url, seconds to the served first frame,
    the viewer's own figure)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    t0 = time.perf_counter()
    process = subprocess.Popen([sys.executable, "-m", "softsim.cli", "view", str(run_dir), "--port", "0",
                                "--no-browser", *extra], env=env, text=True, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # Ctrl-C works
    for line in process.stdout:
        match = URL.search(line)
        if match:
            return process, match.group(1), time.perf_counter() - t0, float(match.group(2)), t0
    process.wait()
    raise RuntimeError(f"softsim view printed no URL (exit {process.returncode})")


def stop(process):
    process.send_signal(signal.SIGINT)
    try:
        process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()


def chromium_driver(width=1000, height=650):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", f"--window-size={width},{height}", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    options.binary_location = shutil.which("chromium")
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=options)


def view_pixels(driver):
    """(RGB of the 3-D canvas, the whole page's RGB), the software-rendering notice dismissed."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    for close in driver.find_elements(By.XPATH, "//*[contains(text(),'Software WebGL')]/ancestor::div[2]//button"):
        try:
            close.click()
        except Exception:
            pass
    canvas = max(driver.find_elements(By.TAG_NAME, "canvas"), key=lambda c: c.rect["width"] * c.rect["height"])
    r = canvas.rect
    page = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"))
    view = page[int(r["y"]):int(r["y"] + r["height"]), int(r["x"]):int(r["x"] + r["width"])]
    return view, page


def body_pixels(view) -> int:
    """Saturated pixels of the view (the coloured body and cables; the floor and background are grey)."""
    v = view.astype(int)
    return int(((v.max(axis=2) - v.min(axis=2)) > 60).sum())


def first_draw(driver, url, t0, timeout=120.0):
    """Seconds from ``t0`` until the page shows the body (two screenshots alike, body drawn)."""
    driver.get(url)
    end, last = time.monotonic() + timeout, -1
    while time.monotonic() < end:
        count = body_pixels(view_pixels(driver)[0])
        if count > 500 and last > 0 and abs(count - last) < 0.02 * count:
            return time.perf_counter() - t0
        last = count
    raise RuntimeError("the page never drew the body")


def main():
    parser = add_mode_arguments(argparse.ArgumentParser(description=__doc__.split("\n\n")[0]))
    parser.add_argument("--run-dir", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=None, help="repetitions (default 3; 1 with --smoke)")
    parser.add_argument("--screenshot", type=Path, default=None)
    parser.add_argument("--frame", type=int, default=-1)
    parser.add_argument("--field", default="displacement")
    parser.add_argument("--camera", default="iso")
    args = parser.parse_args()
    mode = mode_of(args)
    repeat = args.repeat or (1 if mode == "smoke" else 3)
    browser = mode != "smoke" and shutil.which("chromium") is not None
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = args.run_dir or synthetic_run(Path(tmp) / "bar", 10 if mode == "smoke" else 100)
        rows = []
        for k in range(repeat):
            process, url, served, own, t0 = open_command(run_dir, ["--field", args.field])
            row = {"run": run_dir.name, "repetition": k, "to_first_frame_s": served, "viewer_reported_s": own}
            try:
                if browser:
                    driver = chromium_driver()
                    try:
                        row["to_first_draw_s"] = first_draw(driver, url, t0)
                        if args.screenshot is not None and k == repeat - 1:
                            save_screenshot(driver, url, args)
                    finally:
                        driver.quit()
            finally:
                stop(process)
            rows.append(row)
    from softsim.viewer import open_run
    frames = len(open_run(args.run_dir)) if args.run_dir else (10 if mode == "smoke" else 100)
    print(f"softsim view, opening {rows[0]['run']} ({frames} frames); load average {os.getloadavg()[0]:.1f}")
    print(f"{'repetition':>10} {'to first frame s':>17} {'to first draw s':>16}")
    for r in rows:
        draw = f"{r['to_first_draw_s']:.2f}" if "to_first_draw_s" in r else "-"
        print(f"{r['repetition']:>10} {r['to_first_frame_s']:>17.2f} {draw:>16}")
    med = {key: float(np.median([r[key] for r in rows])) for key in ("to_first_frame_s", "to_first_draw_s")
           if all(key in r for r in rows)}
    print("median", "  ".join(f"{k} {v:.2f}" for k, v in med.items()))
    write_json(args.json, "bench_viewer_open", mode, [dict(r, frames=frames) for r in rows], medians=med, **machine())


def save_screenshot(driver, url, args):
    """The view at ``args.frame``, coloured by ``args.field``, from ``args.camera``: typed in the page."""
    from PIL import Image
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    boxes = [e for e in driver.find_elements(By.TAG_NAME, "input")
             if e.get_attribute("type") == "text" and e.rect["width"] > 0 and e.get_attribute("value") == "0"]
    if args.frame != 0 and boxes:
        from softsim.viewer import open_run
        n = len(open_run(args.run_dir)) if args.run_dir else 100
        boxes[0].send_keys(Keys.CONTROL, "a")
        boxes[0].send_keys(str(args.frame % n), Keys.ENTER)
    for button in driver.find_elements(By.XPATH, f"//button[normalize-space()='{args.camera}']"):
        button.click()
    time.sleep(3.0)
    view, page = view_pixels(driver)
    time.sleep(2.0)
    view, page = view_pixels(driver)
    args.screenshot.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(page).save(args.screenshot, optimize=True)
    print(f"screenshot: {args.screenshot}")


if __name__ == "__main__":
    main()
