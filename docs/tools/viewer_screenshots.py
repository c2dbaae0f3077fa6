"""Regenerate the viewer's screenshots in ``docs/images/`` (``viewer_*.png``) by running scenes and
photographing the viewer in headless Chromium (SwiftShader WebGL):

    python docs/tools/viewer_screenshots.py [--out docs/images] [--work out/screenshots]

- ``viewer_finger.png``: ``softsim view`` of ``scenes/finger_obstacle.py``'s run (the finger
  pulled onto the block; cable coloured by tension), bodies coloured by von Mises stress;
- ``viewer_live.png``: ``softsim run scenes/finger_obstacle.py --view``'s live loop, the cable
  pulled 15 mm with its slider, the finger pressed on the block, coloured by von Mises stress;
- ``viewer_trajectory.png``: ``softsim view`` of a robot trajectory (``softsim collect`` with the
  fake robot): the inchworm on its floor with its path.
"""
from __future__ import annotations

import argparse
import io
import shutil
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def browser(width=1280, height=760):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", f"--window-size={width},{height}", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    options.binary_location = shutil.which("chromium") or shutil.which("chromium-browser")
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=options)


def photograph(driver, url, path, settle=6.0, timeout=120.0):
    """Open ``url``, wait until the 3-D view has drawn (its pixels stop changing), save ``path``."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    driver.get(url)
    start, last = time.time(), None
    while time.time() - start < timeout:
        time.sleep(settle)
        for close in driver.find_elements(By.XPATH, "//*[contains(text(),'Software WebGL')]/ancestor::div[2]//button"):
            try:
                close.click()
            except Exception:
                pass
        image = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"))
        coloured = (image.std(axis=2) > 20).mean()
        if last is not None and coloured > 0.02 and np.abs(image.astype(int) - last).mean() < 0.5:
            break
        last = image.astype(int)
    Image.fromarray(image).save(path, optimize=True)
    print(f"{path}: {image.shape[1]}x{image.shape[0]}", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "images")
    parser.add_argument("--work", type=Path, default=REPO / "out" / "screenshots")
    args = parser.parse_args(argv)
    import softsim
    from softsim.cli import main as cli
    from softsim.commands.run import load_scene_script
    from softsim.viewer import LiveFrames, Viewer, open_run
    from softsim.viewer.live import RunControl, add_run_controls, run_live_scene
    from softsim.viewer.sliders import SliderValues

    softsim.init()
    driver = browser()
    try:
        run = args.work / "finger_obstacle"
        run.mkdir(parents=True, exist_ok=True)
        load_scene_script(REPO / "scenes" / "finger_obstacle.py").run(run)
        viewer = Viewer(open_run(run), port=0, field="von Mises")
        viewer.show_frame(len(viewer.source) - 1)
        viewer.load_all()
        photograph(driver, viewer.url, args.out / "viewer_finger.png")
        viewer.stop()

        view = load_scene_script(REPO / "scenes" / "finger_obstacle.py").VIEW
        sliders = [replace(view.sliders[0], initial=0.75 * view.sliders[0].high)]     # the cable pulled 15 mm
        view = replace(view, sliders=sliders)
        viewer = Viewer(LiveFrames("finger_obstacle", "static"), port=0, title="softsim run --view",
                        field="von Mises")
        values = SliderValues(sliders)
        add_run_controls(viewer, RunControl(), sliders, values)
        run_live_scene(view, viewer, RunControl(), steps=0, values=values)
        photograph(driver, viewer.url, args.out / "viewer_live.png")
        viewer.stop()

        walk = args.work / "experiment"
        assert cli(["collect", "--policy", "random", "--steps", "40", "--out", str(walk), "--robot", "fake",
                    "--workers", "1", "--no-progress"]) == 0
        viewer = Viewer(open_run(walk), port=0, field="region")
        viewer.show_frame(len(viewer.source) - 1)
        photograph(driver, viewer.url, args.out / "viewer_trajectory.png")
        viewer.stop()
    finally:
        driver.quit()


if __name__ == "__main__":
    main()
