"""``softsim view RUN_DIR`` and ``softsim run SCRIPT --view``: they print the URL, serve the viewer's
page there, and stop cleanly (exit code 0) on Ctrl-C; ``softsim run`` without ``--view`` prints the
summary alone (after Taichi's banner), as before."""
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from _viewer_helpers import write_run_folder

URL = re.compile(r"serving (http://127\.0\.0\.1:\d+/)")


def start(args, cwd):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # A child of a background job in a non-interactive shell starts with SIGINT ignored, and Python
    # then installs no KeyboardInterrupt handler: restore the default, as a terminal's Ctrl-C has it.
    return subprocess.Popen([sys.executable, "-m", "softsim.cli", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for_url(process, timeout=60.0):
    lines, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        match = URL.search(line)
        if match:
            return match.group(1), lines
    process.kill()
    pytest.fail("no URL printed:\n" + "".join(lines))


def interrupt(process):
    process.send_signal(signal.SIGINT)
    out, _ = process.communicate(timeout=30)
    return process.returncode, out


def test_view_serves_the_page_and_stops_on_ctrl_c(tmp_path):
    write_run_folder(tmp_path / "run", frames=3)
    process = start(["view", str(tmp_path / "run"), "--port", "0", "--no-browser"], tmp_path)
    url, lines = wait_for_url(process)
    assert "bar, 3 frames" in lines[-1] and "first frame ready" in lines[-1]
    page = urllib.request.urlopen(url, timeout=10).read().decode()
    assert "<html" in page.lower()
    code, out = interrupt(process)
    assert code == 0 and "softsim view: stopped" in out and "Traceback" not in out


def test_view_of_a_folder_without_a_run_is_a_one_line_error(tmp_path):
    result = subprocess.run([sys.executable, "-m", "softsim.cli", "view", str(tmp_path), "--no-browser"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "no .pvd series and no trajectory" in result.stderr and "Traceback" not in result.stderr


SCRIPT = '''
"""A scene script without Taichi: writes three frames of the viewer tests' bar, one per step."""
import sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from _viewer_helpers import write_run_folder

def run(out_dir, steps=None, progress=None):
    n = steps or 3
    bar = progress(total=n, desc="bar") if progress else None
    for k in range(1, n + 1):
        write_run_folder(Path(out_dir), frames=k)
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    return {{"frames": n}}
'''


def test_run_view_follows_the_script_then_keeps_serving_until_ctrl_c(tmp_path):
    script = tmp_path / "bar_scene.py"
    script.write_text(SCRIPT.format(tests=str(Path(__file__).parent)))
    process = start(["run", str(script), "--out", str(tmp_path / "out"), "--view", "--port", "0",
                     "--no-browser", "--quiet"], tmp_path)
    url, _ = wait_for_url(process)
    assert "<html" in urllib.request.urlopen(url, timeout=10).read().decode().lower()
    lines = []
    end = time.monotonic() + 60
    while time.monotonic() < end and not any("still serving" in line for line in lines):
        lines.append(process.stdout.readline())
    assert "frames: 3\n" in lines
    code, out = interrupt(process)
    assert code == 0 and "stopped" in out and "Traceback" not in out


def test_run_without_view_prints_only_the_summary(tmp_path):
    script = tmp_path / "bar_scene.py"
    script.write_text(SCRIPT.format(tests=str(Path(__file__).parent)))
    result = subprocess.run([sys.executable, "-m", "softsim.cli", "run", str(script), "--out", str(tmp_path / "o"),
                             "--quiet"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    lines = [line for line in result.stdout.splitlines() if not line.startswith("[Taichi]")]
    assert lines == ["frames: 3"]
