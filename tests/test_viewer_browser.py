"""The static HTML replay really draws the robot: headless Chromium renders it (WebGL on SwiftShader).

Skipped when no Chromium is installed, except in CI (``STEADYSTEP_CI=1``: ``.ci/run`` installs Debian's
``chromium``), where that fails. The flags that make WebGL work headless are in
``steadystep.viewer.browser.CHROMIUM_FLAGS``.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import missing
from PIL import Image

from steadystep.viewer import export_static_html, synthetic_record
from steadystep.viewer.browser import find_chromium, screenshot_html

pytestmark = pytest.mark.browser

SIZE = (800, 600)


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        missing("no chromium or chromium-browser on PATH (install it: apt-get install -y chromium)")
    return path


@pytest.fixture(scope="module")
def page(tmp_path_factory, biped):
    # 2 s replay: the trunk sways, and the CoM-shift arrow turns at the second decision (t = 1 s)
    record = synthetic_record(duration=2.0, biped=biped)
    return export_static_html(record, tmp_path_factory.mktemp("html") / "replay.html")


def rgb(png) -> np.ndarray:
    with Image.open(png) as im:
        return np.asarray(im.convert("RGB"), dtype=float) / 255.0


@pytest.fixture(scope="module")
def end_image(chromium, page):
    """The page after the whole replay (2 s of animation, 3.5 s of virtual time)."""
    return rgb(screenshot_html(page, page.with_name("end.png"), SIZE, budget_ms=3500, chromium=chromium))


def test_static_html_draws_the_robot_at_the_centre(end_image):
    img = end_image
    h, w, _ = img.shape
    assert (w, h) == SIZE
    background = img[2, 2]  # top-left corner: the sky gradient, above the ground
    centre = img[int(h * 0.3) : int(h * 0.7), int(w * 0.38) : int(w * 0.62)]
    differs = np.abs(centre - background).max(axis=2) > 0.15
    assert differs.mean() > 0.5, f"only {differs.mean():.0%} of the centre differs from the background"
    # the robot's own URDF colours: orange limbs (0.85, 0.55, 0.15) and the blue trunk (0.2, 0.35, 0.7)
    r, g, b = centre[..., 0], centre[..., 1], centre[..., 2]
    orange = (r - g > 0.12) & (g - b > 0.12)
    blue = (b - r > 0.25) & (b - g > 0.15) & (g < 0.55)
    assert orange.mean() > 0.03, f"limb-coloured pixels: {orange.mean():.1%}"
    assert blue.mean() > 0.10, f"trunk-coloured pixels: {blue.mean():.1%}"
    # and nothing in the sky (top rows, left of meshcat's "Open Controls" bar): framed, not cropped
    sky = img[: int(h * 0.15), : int(w * 0.6)]
    assert (np.abs(sky - background).max(axis=2) > 0.15).mean() < 0.02


def test_static_html_holds_the_whole_replay(chromium, page, end_image, tmp_path):
    """``#t=`` pauses the replay at a time: the first decision's arrow and sway differ from the end's."""
    early = rgb(
        screenshot_html(page, tmp_path / "early.png", SIZE, budget_ms=1500, chromium=chromium, at=0.4)
    )
    changed = np.abs(early - end_image).max(axis=2) > 0.1
    assert changed.mean() > 0.01, "the replay at t = 0.4 s looks like its end: the animation is not applied"
