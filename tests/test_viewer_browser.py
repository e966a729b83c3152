"""wmm.viewer in a real browser: headless Chromium against the live server and replay.html.

Each page must hold a WebGL canvas; hiding the robot must change the picture (the robot is
drawn); two different times must give different pictures (it moves). Needs the Debian
packages chromium and chromium-driver; under CI=true these tests always run.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile

import numpy as np
import pytest
from PIL import Image

from wmm import load_paper_robot
from wmm.scenario.scenario import parse_scenario
from wmm.simulation.simulate import simulate
from wmm.viewer import LiveViewer, Trajectory, write_replay
from wmm.viewer.scene import HEADING, ROBOT, TRAILS

CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
if os.environ.get("CI") != "true" and not (shutil.which("chromium") and
                                           os.path.exists(CHROMEDRIVER)):
    pytest.skip("chromium / chromium-driver not installed (under CI=true this fails instead)",
                allow_module_level=True)

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.support.wait import WebDriverWait  # noqa: E402

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
         "--enable-unsafe-swiftshader", "--window-size=1280,800")
CHANGED_PIXELS = 200
"""Two pictures differ when at least this many pixels differ by more than 32 in a channel."""
SCENE = "viewer.scene_tree.children.meshcat.children.wmm"


@pytest.fixture(scope="module")
def robot():
    return load_paper_robot()


@pytest.fixture(scope="module")
def run(robot) -> Trajectory:
    scenario = parse_scenario({"simulation": {"t_final": 20.0}}, robot)
    result = simulate(robot, scenario.apf(), scenario.start_configuration(robot),
                      options=scenario.options)
    return Trajectory(result.arrays["t"], result.arrays["q"], scenario.goal_X)


@pytest.fixture(scope="module")
def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="wmm-chromium-")
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_script_timeout(20)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def wait_until(driver, script: str) -> None:
    WebDriverWait(driver, 20, poll_frequency=0.05).until(lambda d: d.execute_script(script))


def screenshot(driver) -> np.ndarray:
    """The page after two more animation frames (so the last change is rendered)."""
    driver.execute_async_script("const done = arguments[0]; viewer.set_dirty(); "
                                "requestAnimationFrame(() => requestAnimationFrame(done));")
    return np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB"),
                      dtype=int)


def changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a - b).max(axis=2) > 32).sum())


def assert_webgl_canvas(driver) -> None:
    assert driver.execute_script(
        "const c = document.querySelector('#meshcat-pane canvas');"
        "const gl = viewer.renderer.getContext();"
        "return c === viewer.renderer.domElement && c.width > 0 && c.height > 0 && "
        "(gl instanceof WebGLRenderingContext || gl instanceof WebGL2RenderingContext);")


def test_replay_html_plays_offline_and_moves(robot, run, browser, tmp_path):
    path = write_replay(tmp_path, robot, run)
    html = path.read_text()
    assert "<script src" not in html and "MeshCat.Viewer" in html  # the viewer JS is inlined
    browser.get(path.as_uri())
    wait_until(browser, "return window.viewer && viewer.animator.duration > 0")
    assert_webgl_canvas(browser)
    duration = browser.execute_script("viewer.animator.pause(); viewer.animator.seek(0);"
                                      "return viewer.animator.duration;")
    assert duration == pytest.approx(20.0, abs=0.05)  # a 20 s run plays in real time
    start = screenshot(browser)
    browser.execute_script(f"{SCENE}.children.{ROBOT}.object.visible = false;")
    assert changed_pixels(start, screenshot(browser)) > CHANGED_PIXELS  # the robot is drawn
    browser.execute_script(f"{SCENE}.children.{ROBOT}.object.visible = true;"
                           f"{SCENE}.children.{TRAILS}.object.visible = false;")
    still = screenshot(browser)
    browser.execute_script(f"viewer.animator.seek({0.9 * duration});")
    later = screenshot(browser)
    assert changed_pixels(still, later) > CHANGED_PIXELS  # the robot moves (trails hidden)
    Image.fromarray(later.astype(np.uint8)).save(tmp_path / "replay_late.png")


def test_live_viewer_draws_and_streams(robot, run, browser, tmp_path):
    viewer = LiveViewer(robot, run.q[0], run.goal, port=None, speed=1000.0)
    try:
        assert viewer.url.startswith("http://127.0.0.1:")
        browser.get(viewer.url)
        wait_until(browser, "return window.viewer && viewer.connection.readyState === 1 && "
                            f"{SCENE} !== undefined && {SCENE}.children.{ROBOT} !== undefined")
        assert_webgl_canvas(browser)

        def shown(q: np.ndarray) -> np.ndarray:
            """Show q, wait until the browser has the new heading arrow pose, screenshot."""
            viewer.show(q)
            x = viewer.scene.platform_pose(q).translation[0]
            wait_until(browser, f"return Math.abs({SCENE}.children.{HEADING}.object.position.x"
                                f" - ({x})) < 1e-6")
            return screenshot(browser)

        start = shown(run.q[0])
        viewer.scene.vis[ROBOT].set_property("visible", False)
        wait_until(browser, f"return {SCENE}.children.{ROBOT}.object.visible === false")
        assert changed_pixels(start, screenshot(browser)) > CHANGED_PIXELS  # the robot is drawn
        viewer.scene.vis[ROBOT].set_property("visible", True)
        viewer.scene.vis[TRAILS].set_property("visible", False)
        wait_until(browser, f"return {SCENE}.children.{TRAILS}.object.visible === false")
        before = shown(run.q[0])
        viewer.replay(run)  # streamed through the same path as simulate(on_sample=viewer)
        after = shown(run.q[-1])
        assert changed_pixels(before, after) > CHANGED_PIXELS  # the robot moved
        Image.fromarray(after.astype(np.uint8)).save(tmp_path / "live_end.png")
    finally:
        viewer.close()
