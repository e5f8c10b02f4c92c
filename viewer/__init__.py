"""3-D views of the biped, its terrain and its plans in meshcat: live, or as a self-contained HTML file.

Two ways to use it::

    from steadystep.sim.physics.record import load_record
    from steadystep.viewer import SceneViewer, export_static_html
    with SceneViewer.open() as viewer:          # a meshcat server on 127.0.0.1 only; prints its URL
        viewer.show_record(load_record("episode.npz"), speed=0.5)
    export_static_html("episode.npz", "episode.html")   # no server: one file, works offline

The room sits above ``sim``, whose record format (:mod:`steadystep.sim.physics.record`) it reads; it runs no
physics. The names below load their module (and meshcat) on first use.
"""

from steadystep.core.lazy import lazy_exports

_EXPORTS = {
    "ARROW_GAIN": "scene",
    "SceneViewer": "scene",
    "export_static_html": "replay",
    "record_to_animation": "replay",
    "synthetic_record": "synthetic",
}
"""Each public name and the module that defines it."""

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
