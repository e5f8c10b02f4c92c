"""A recorded episode as a meshcat animation, or as one self-contained HTML file (no server, no
network): what ``steadystep view --html`` and the reproduction's ``replay.html`` write."""

from __future__ import annotations

import os
from pathlib import Path

from meshcat.animation import Animation

from steadystep.core.errors import ViewerError
from steadystep.core.files import atomic_write_text
from steadystep.sim.physics.record import EpisodeRecord, load_record
from steadystep.viewer.scene import DEFAULT_FPS, SceneViewer


def _as_record(record) -> EpisodeRecord:
    return record if isinstance(record, EpisodeRecord) else load_record(record)


def record_to_animation(record, fps: float = DEFAULT_FPS, biped=None, follow: bool = True) -> Animation:
    """The replay of ``record`` (an EpisodeRecord or an NPZ path) as a meshcat Animation whose tracks
    address the nodes :class:`SceneViewer` draws (``/meshcat/steadystep/...``)."""
    return SceneViewer.offline(biped).record_to_animation(_as_record(record), fps=fps, follow=follow)


def _caption(record: EpisodeRecord) -> str:
    meta = record.meta
    parts = [
        f"{k} {meta[k]}"
        for k in ("robot", "mode", "terrain", "seed", "policy")
        if meta.get(k) not in (None, "")
    ]
    if "fell" in meta:
        reason = f" ({meta['fall_reason']})" if meta.get("fall_reason") else ""
        parts.append(f"fell{reason}" if meta["fell"] else "no fall")
    parts.append(f"{record.duration:.1f} s")
    return "steadystep replay: " + ", ".join(parts)


def export_static_html(
    record, out_path: str | os.PathLike, fps: float = DEFAULT_FPS, biped=None, follow: bool = True
) -> Path:
    """Write the replay of ``record`` (an EpisodeRecord or an NPZ path) as one self-contained HTML file
    (meshcat's viewer inlined, the replay as an animation that plays on load; no server, no network).
    The file is written atomically. Returns its path."""
    record = _as_record(record)
    out = Path(out_path)
    viewer = SceneViewer.offline(biped, title=f"steadystep: {Path(record.source).name}")
    viewer.show_record_animation(record, fps=fps, follow=follow)
    viewer.vis.window.caption = _caption(record)
    page = viewer.static_html()
    try:
        atomic_write_text(out, page)
    except OSError as exc:
        raise ViewerError(f"{out}: cannot write ({exc.strerror or exc})") from None
    return out
