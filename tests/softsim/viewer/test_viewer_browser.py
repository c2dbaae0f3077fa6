"""The viewer in a real browser: headless Chromium (SwiftShader WebGL) driven by selenium draws the
body, recolours it when the colour field changes, and shows another frame when the time slider's
box is edited in the page. Skipped, saying why, only where Chromium or its driver is absent."""
import io
import shutil
import time

import numpy as np
import pytest

from _viewer_helpers import write_run_folder

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if shutil.os.path.exists(
    "/usr/bin/chromedriver") else None)

pytestmark = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="the browser test needs Chromium and chromedriver (Debian: apt-get install chromium chromium-driver); "
           f"found chromium={CHROMIUM}, chromedriver={CHROMEDRIVER}")

ORANGE_HUE, BLUE_HUE = (0.03, 0.13), (0.52, 0.62)     # tab10's region 1 and region 0, lit or shaded


@pytest.fixture
def browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    for arg in ("--headless=new", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--window-size=720,480", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    options.binary_location = CHROMIUM
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


@pytest.fixture
def viewer(tmp_path):
    from softsim.viewer import Viewer, open_run

    write_run_folder(tmp_path / "run", frames=3)
    v = Viewer(open_run(tmp_path / "run"), host="127.0.0.1", port=0, field="region")
    v.show_frame(2)
    yield v
    v.stop()


def canvas_pixels(driver):
    """RGB of the 3-D view (the canvas left of the control panel), the software-rendering notice
    dismissed (or, when it cannot be, the top of the view blanked) and the axes gizmo blanked."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    top = 0
    if not getattr(driver, "notice_closed", False):
        for close in driver.find_elements(By.XPATH, "//*[contains(text(),'Software WebGL')]/ancestor::div[2]//button"):
            try:
                close.click()
                driver.notice_closed = True
            except Exception:
                top = 160
    canvas = max(driver.find_elements(By.TAG_NAME, "canvas"), key=lambda c: c.rect["width"] * c.rect["height"])
    r = canvas.rect
    image = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"))
    view = image[int(r["y"]):int(r["y"] + r["height"]), int(r["x"]):int(r["x"] + r["width"])].copy()
    view[:top] = 255
    view[-80:, :80] = 255       # the axes gizmo (red, green, blue) in the lower left corner
    return view


def hue_masks(rgb):
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(rgb / 255.0)
    saturated = (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.15)
    def band(lo_hi):
        return saturated & (hsv[..., 0] >= lo_hi[0]) & (hsv[..., 0] <= lo_hi[1])
    return saturated, band(ORANGE_HUE), band(BLUE_HUE)


def wait_for(driver, condition, timeout=20.0):
    """Screenshots until ``condition(pixels)`` holds; returns the pixels (fails after ``timeout``)."""
    end = time.monotonic() + timeout
    while True:
        pixels = canvas_pixels(driver)
        if condition(pixels) or time.monotonic() > end:
            return pixels
        time.sleep(0.3)


def test_the_page_draws_the_body_recolours_it_and_follows_the_time_slider(viewer, browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    browser.get(viewer.url)
    # 1. the body is drawn: its two regions in their legend colours, region 0 (x < L/2, blue) left of
    #    region 1 (the tip half, orange), both inside the 3-D view
    def regions_drawn(p):
        _, orange, blue = hue_masks(p)
        return orange.sum() > 300 and blue.sum() > 300
    pixels = wait_for(browser, regions_drawn)
    saturated, orange, blue = hue_masks(pixels)
    assert orange.sum() > 300 and blue.sum() > 300, (orange.sum(), blue.sum())
    assert np.argwhere(blue)[:, 1].mean() < np.argwhere(orange)[:, 1].mean()
    body_area = saturated.sum()

    # 2. colouring by displacement: the region colours go; the bent tip is yellow-green (viridis' top)
    viewer.set_field("displacement")
    def displacement_drawn(p):
        s, orange, _ = hue_masks(p)
        return orange.sum() < 0.05 * body_area and s.sum() > 0.5 * body_area
    pixels = wait_for(browser, displacement_drawn)
    saturated, orange, _ = hue_masks(pixels)
    assert orange.sum() < 0.05 * body_area, "the region colours stayed after the field changed"
    from matplotlib.colors import rgb_to_hsv
    hue = rgb_to_hsv(pixels / 255.0)[..., 0]
    high_end = saturated & (hue > 0.14) & (hue < 0.35)           # viridis' green and yellow
    assert high_end.sum() > 100, "the bent frame shows no large displacement"

    # 3. the time slider (its number box, typed in the page) goes back to frame 0: no displacement,
    #    so the whole body takes viridis' low end (purple) and the green-yellow tip is gone
    box = next(e for e in browser.find_elements(By.TAG_NAME, "input")
               if e.get_attribute("type") == "text" and e.get_attribute("value") == "2" and e.rect["width"] > 0)
    box.send_keys(Keys.CONTROL, "a")
    box.send_keys("0", Keys.ENTER)
    def first_frame_drawn(p):
        s = hue_masks(p)[0]
        h = rgb_to_hsv(p / 255.0)[..., 0]
        return (s & (h > 0.14) & (h < 0.35)).sum() < 20
    pixels = wait_for(browser, first_frame_drawn)
    assert viewer.player.index == 0, "the slider's box did not move the server's time"
    saturated = hue_masks(pixels)[0]
    hue = rgb_to_hsv(pixels / 255.0)[..., 0]
    assert (saturated & (hue > 0.14) & (hue < 0.35)).sum() < 20, "frame 0 still shows the bent frame's colours"
    assert ((hue > 0.7) & saturated).sum() > 0.3 * body_area, "frame 0's body is not drawn in viridis' low end"
