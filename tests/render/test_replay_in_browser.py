"""The HTML replay in a real browser (issue 12, item 3): headless Debian Chromium through
playwright loads the page offline (every request other than file: and data: is blocked, and
none is attempted) with no console error, draws a 3-D scene (the canvas is not blank), plays
and pauses, and two timeline positions differ where the robot and the displaced object are.
Screenshots are kept in pytest's tmp_path and in build/test-artifacts/render/."""

from __future__ import annotations

import io
import shutil

import numpy as np
import pytest
from PIL import Image

VIEWPORT = {"width": 800, "height": 560}
MARGIN_PX = 40
"""Pixels around the projected robot and object that the compared region includes."""


@pytest.fixture(scope="module")
def opened(browser, paper_lab_page):
    """The replay open in a page (one load for the module's tests: loading takes seconds in a
    software-rendered browser), with what it tried to fetch and the errors it logged."""
    page = browser.new_page(viewport=VIEWPORT)
    attempted: list[str] = []
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))

    def route(request_route):
        url = request_route.request.url
        if url.startswith(("file:", "data:")):
            request_route.continue_()
        else:
            attempted.append(url)
            request_route.abort()

    page.route("**/*", route)
    page.goto(paper_lab_page.as_uri())
    page.wait_for_function("window.envmanipReplay !== undefined")
    yield page, attempted, errors
    page.close()


def _image(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _keep(png: bytes, name: str, tmp_path, artifacts) -> None:
    (tmp_path / name).write_bytes(png)
    shutil.copyfile(tmp_path / name, artifacts / name)


def _screen_box(page, t: float, nodes: list[list[str]]) -> tuple[int, int, int, int]:
    """The pixel box (x0, y0, x1, y1) of the nodes' origins at time ``t``, as the camera sees them."""
    points = page.evaluate("""([t, nodes]) => {
        envmanipReplay.seek(t);
        viewer.render();
        const canvas = viewer.renderer.domElement.getBoundingClientRect();
        return nodes.map(path => {
            const object = viewer.scene_tree.find(path).object;
            object.updateMatrixWorld(true);
            const v = object.getWorldPosition(viewer.camera.position.clone()).project(viewer.camera);
            return [canvas.left + (v.x + 1) / 2 * canvas.width, canvas.top + (1 - v.y) / 2 * canvas.height];
        });
    }""", [t, nodes])
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return int(min(xs)) - MARGIN_PX, int(min(ys)) - MARGIN_PX, int(max(xs)) + MARGIN_PX, int(max(ys)) + MARGIN_PX


def test_the_page_loads_offline_without_errors_and_draws_the_scene(opened, tmp_path, artifacts):
    page, attempted, errors = opened
    page.wait_for_timeout(300)
    png = page.locator("#meshcat-pane canvas").screenshot()
    _keep(png, "replay_loaded.png", tmp_path, artifacts)
    assert attempted == []
    assert errors == []
    image = _image(png)
    colours = len(np.unique(image.reshape(-1, 3), axis=0))
    assert colours > 200 and image.std() > 20  # a lit 3-D scene, not a blank or one-colour canvas
    assert page.evaluate("envmanipReplay.duration") > 0


@pytest.mark.slow  # seconds of animation in a software-rendered browser: .ci/run's second step
def test_play_advances_the_timeline_and_pause_stops_it(opened):
    page, _, errors = opened
    page.click("#envmanip-play")
    page.wait_for_timeout(700)
    assert page.evaluate("viewer.animator.playing")
    assert page.evaluate("envmanipReplay.time()") > 0.2
    page.click("#envmanip-play")
    assert not page.evaluate("viewer.animator.playing")
    stopped = page.evaluate("envmanipReplay.time()")
    page.wait_for_timeout(300)
    assert page.evaluate("envmanipReplay.time()") == stopped
    assert errors == []


@pytest.mark.slow  # screenshots of a software-rendered browser: .ci/run's second step
def test_two_timeline_positions_differ_where_the_robot_and_the_displaced_object_are(
        opened, paper_lab_plan, tmp_path, artifacts):
    page, _, errors = opened
    spans = page.evaluate("envmanipReplay.spans")
    carry = next(s for s in spans if s["action"] == "displace")
    obj = paper_lab_plan.steps[carry["index"]].object
    nodes = [["robot"], ["objects", obj]]
    before, after = carry["start"], carry["end"]
    box = _screen_box(page, before, nodes)
    later = _screen_box(page, after, nodes)
    x0, y0 = max(0, min(box[0], later[0])), max(0, min(box[1], later[1]))
    x1, y1 = min(VIEWPORT["width"], max(box[2], later[2])), min(VIEWPORT["height"], max(box[3], later[3]))
    page.evaluate("envmanipReplay.pause()")
    page.evaluate(f"envmanipReplay.seek({before})")
    first = page.screenshot()
    label = page.inner_text("#envmanip-action")
    page.evaluate(f"envmanipReplay.seek({after})")
    second = page.screenshot()
    _keep(first, "replay_displace_start.png", tmp_path, artifacts)
    _keep(second, "replay_displace_end.png", tmp_path, artifacts)
    assert f"{carry['index'] + 1}/{len(spans)} · displace" in label and obj in label
    region = np.abs(_image(first) - _image(second))[y0:y1, x0:x1].max(axis=2)
    assert region.size and (region > 30).mean() > 0.01, "robot and object did not move on screen"
    assert errors == []
