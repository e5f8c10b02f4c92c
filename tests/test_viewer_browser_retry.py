"""screenshot_html against a stand-in for Chromium (a shell script): a run that hangs is stopped and
started again; one that fails at once is not. No Chromium is needed."""

from __future__ import annotations

import stat

import pytest

from steadystep.core.errors import ViewerError
from steadystep.viewer.browser import screenshot_html

HANGS_ONCE = """#!/bin/sh
# the first run hangs; later runs write the --screenshot file
for a in "$@"; do case "$a" in --screenshot=*) png="${a#--screenshot=}";; esac; done
if [ -e "$MARK" ]; then printf 'png' > "$png"; exit 0; fi
touch "$MARK"; exec sleep 30
"""
FAILS = """#!/bin/sh
echo "no display"; touch "$MARK.$$"; exit 3
"""


def _stand_in(tmp_path, body: str, monkeypatch) -> str:
    path = tmp_path / "chromium"
    path.write_text(body)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("MARK", str(tmp_path / "mark"))
    return str(path)


@pytest.fixture
def page(tmp_path):
    html = tmp_path / "page.html"
    html.write_text("<html></html>")
    return html


def test_a_chromium_that_hangs_is_started_again(tmp_path, page, monkeypatch):
    chromium = _stand_in(tmp_path, HANGS_ONCE, monkeypatch)
    png = screenshot_html(page, tmp_path / "out.png", timeout=1.0, chromium=chromium)
    assert png.read_bytes() == b"png"


def test_a_chromium_that_hangs_every_time_gives_up_after_its_attempts(tmp_path, page, monkeypatch):
    chromium = _stand_in(tmp_path, HANGS_ONCE.replace('[ -e "$MARK" ]', "false"), monkeypatch)
    with pytest.raises(ViewerError, match=r"run 2 of 2\): no output within 0.5 s"):
        screenshot_html(page, tmp_path / "out.png", timeout=0.5, chromium=chromium)
    assert not (tmp_path / "out.png").exists()


def test_a_chromium_that_fails_at_once_is_not_started_again(tmp_path, page, monkeypatch):
    chromium = _stand_in(tmp_path, FAILS, monkeypatch)
    with pytest.raises(ViewerError, match=r"exit 3, run 1 of 2\): no display"):
        screenshot_html(page, tmp_path / "out.png", chromium=chromium)
    assert len(list(tmp_path.glob("mark.*"))) == 1
