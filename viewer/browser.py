"""Screenshots of the viewer's static HTML in headless Chromium (for the browser test and the docs).

WebGL in headless Chromium (tested with Debian's Chromium 156) renders through SwiftShader, Chromium's
CPU implementation, selected with ``--use-angle=swiftshader``; since Chromium 137 the automatic fallback
to it for WebGL is off unless ``--enable-unsafe-swiftshader`` is given (without it newer builds give no
WebGL context). The old ``--use-gl=swiftshader`` is no longer accepted: the page stays blank.
``--virtual-time-budget`` lets the page run that many milliseconds of (virtual) time, animation included,
before the screenshot is taken.

    python -m steadystep.viewer.browser replay.html replay.png [--size 800x600] [--budget-ms 3000] [--at 1.5]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from steadystep.core.errors import ViewerError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",  # needed as root and in containers
    "--disable-gpu",
    "--use-angle=swiftshader",  # WebGL on the CPU (SwiftShader)
    "--enable-unsafe-swiftshader",  # allow WebGL on SwiftShader (Chromium >= 137)
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--hide-scrollbars",
)


def find_chromium() -> str | None:
    """Path of a Chromium (or Chrome) executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium_command(
    chromium: str, url: str, png: Path, profile: Path, size=(800, 600), budget_ms: int = 3000
) -> list[str]:
    return [
        chromium,
        *CHROMIUM_FLAGS,
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        f"--virtual-time-budget={int(budget_ms)}",
        f"--screenshot={png}",
        url,
    ]


def screenshot_html(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike,
    size: tuple[int, int] = (800, 600),
    budget_ms: int = 3000,
    timeout: float = 90.0,
    chromium: str | None = None,
    at: float | None = None,
    attempts: int = 2,
) -> Path:
    """Load ``html_path`` (a file) in headless Chromium with a fresh profile and save a ``size``
    screenshot to ``png_path`` after ``budget_ms`` of virtual time; with ``at``, of the replay paused
    at ``at`` seconds (the page's ``#t=`` option). A Chromium that writes nothing within ``timeout``
    seconds is stopped and started again, up to ``attempts`` runs in all: headless Chromium now and then
    hangs without writing anything, and the next run goes through. ViewerError if Chromium is missing,
    fails or writes no image."""
    chromium = chromium or find_chromium()
    if chromium is None:
        raise ViewerError(f"no Chromium found on PATH (looked for {', '.join(CHROMIUM_NAMES)})")
    html = Path(html_path).resolve()
    if not html.is_file():
        raise ViewerError(f"{html}: no such file")
    png = Path(png_path).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    url = html.as_uri() + (f"#t={at:.3f}" if at is not None else "")
    runs = 0
    while True:
        runs += 1
        with contextlib.suppress(FileNotFoundError):
            png.unlink()
        returncode, output, hung = _run_chromium(chromium, url, png, size, budget_ms, timeout)
        if png.is_file() and png.stat().st_size > 0:
            return png
        if not hung or runs >= attempts:
            break
    tail = output.decode("utf-8", "replace").strip().splitlines()[-3:]
    detail = " | ".join(tail) if tail else f"no output within {timeout:g} s"
    raise ViewerError(
        f"Chromium wrote no screenshot of {html} (exit {returncode}, run {runs} of {attempts}): {detail}"
    )


def _run_chromium(
    chromium: str, url: str, png: Path, size: tuple[int, int], budget_ms: int, timeout: float
) -> tuple[int, bytes, bool]:
    """One headless run with a fresh profile: (its exit code, its output, whether it hung past
    ``timeout`` seconds and was stopped)."""
    with tempfile.TemporaryDirectory(prefix="steadystep-chromium-") as profile:
        cmd = chromium_command(chromium, url, png, Path(profile), size, budget_ms)
        proc = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        hung = False
        try:
            output, _ = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            output, hung = b"", True
        finally:
            # Chromium's helper processes share its new process group: stop them all with it.
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, output, hung


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html")
    parser.add_argument("png")
    parser.add_argument("--size", default="800x600", help="WIDTHxHEIGHT in pixels")
    parser.add_argument("--budget-ms", type=int, default=3000, help="virtual time before the screenshot")
    parser.add_argument("--at", type=float, help="show the replay paused at this time (s)")
    args = parser.parse_args(argv)
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
        out = screenshot_html(args.html, args.png, (w, h), args.budget_ms, at=args.at)
    except (ValueError, ViewerError) as exc:
        sys.stderr.write(f"{exc}\n")
        return 2
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
