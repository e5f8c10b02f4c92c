"""Where the scene goes: a live meshcat server (through a ZeroMQ connection with timeouts), or an
offline window that keeps the scene tree and writes it as one self-contained HTML page; and the sinks
that pose nodes live or as animation keyframes."""

from __future__ import annotations

import base64
import html
import json
import time
from collections.abc import Sequence
from pathlib import Path

import meshcat
import umsgpack
import zmq
from meshcat.animation import Animation, AnimationClip
from meshcat.path import Path as MeshcatPath
from meshcat.visualizer import ViewerWindow

from steadystep.core.errors import ViewerError
from steadystep.viewer.geometry import IDENTITY, homogeneous

REQUEST_TIMEOUT_MS = 15000
"""How long a request to the live server may take before it counts as dead (ms)."""


class LiveSink:
    def __init__(self, root):
        self.root = root

    def pose(self, path: str, pos, quat=IDENTITY, scale=None) -> None:
        node = self.root[path] if path else self.root
        node.set_transform(homogeneous(pos, quat, scale))


class AnimationSink:
    def __init__(self, animation: Animation, root_path: MeshcatPath, fps: float):
        self.animation = animation
        self.root_path = root_path
        self.fps = fps
        self.frame = 0.0

    def _clip(self, path: str) -> AnimationClip:
        key = self.root_path.append(path) if path else self.root_path
        clip = self.animation.clips.get(key)
        if clip is None:
            clip = self.animation.clips[key] = AnimationClip(fps=self.fps)
        return clip

    def pose(self, path: str, pos, quat=None, scale=None) -> None:
        clip = self._clip(path)
        clip.set_property(self.frame, "position", "vector3", [float(v) for v in pos])
        if quat is not None:
            clip.set_property(self.frame, "quaternion", "quaternion", [float(v) for v in quat])
        if scale is not None:
            clip.set_property(self.frame, "scale", "vector3", [float(v) for v in scale])


class LiveWindow(ViewerWindow):
    """meshcat's ViewerWindow talking to an already running server, with request timeouts (a dead
    server raises ViewerError instead of blocking forever) and a close()."""

    def __init__(self, zmq_url: str, web_url: str | None = None):
        self.server_proc = None
        self.zmq_url = zmq_url
        self.zmq_socket = None
        self.connect_zmq()
        if web_url is None:
            web_url = self._request(lambda: self.zmq_socket.send(b"url")).decode("utf-8")
            self.connect_zmq()  # as meshcat does: asking for the URL first confuses the server otherwise
        self.web_url = web_url

    def connect_zmq(self):
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, REQUEST_TIMEOUT_MS)
        self.zmq_socket.setsockopt(zmq.SNDTIMEO, REQUEST_TIMEOUT_MS)
        self.zmq_socket.connect(self.zmq_url)

    def _request(self, send) -> bytes:
        try:
            send()
            return self.zmq_socket.recv()
        except zmq.Again:
            raise ViewerError(f"the meshcat server at {self.zmq_url} does not answer") from None

    def send(self, command):
        data = command.lower()
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        self._request(lambda: self.zmq_socket.send_multipart(frames))

    def get_scene(self):
        return self._request(lambda: self.zmq_socket.send(b"get_scene")).decode("utf-8")

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a browser is connected (True), or ``timeout`` seconds pass (False)."""
        self.zmq_socket.send(b"wait")
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            if self.zmq_socket.poll(200):
                self.zmq_socket.recv()
                return True
            if deadline is not None and time.monotonic() > deadline:
                self.connect_zmq()  # the REQ socket still waits for its reply: start afresh
                return False

    def close(self):
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
            self.zmq_socket = None


class _Node:
    __slots__ = ("children", "object", "properties", "transform")

    def __init__(self):
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []
        self.children: dict[str, _Node] = {}


class OfflineWindow:
    """Stands in for meshcat's ViewerWindow without any server: keeps the scene tree the way meshcat's
    server does (the last object and transform per path, the properties set since the object) and
    writes it out as one self-contained HTML page."""

    web_url = None
    zmq_url = None

    def __init__(self, title: str = "steadystep"):
        self.root = _Node()
        self.animation: bytes | None = None
        self.title = title
        self.caption = ""

    def _find(self, path: list[str]) -> _Node:
        node = self.root
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_animation":
            self.animation = packed
        elif kind == "set_object":
            node = self._find(path)
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            self._find(path).transform = packed
        elif kind == "set_property":
            self._find(path).properties.append(packed)
        elif kind == "delete":
            if not path:
                self.root = _Node()
            else:
                self._find(path[:-1]).children.pop(path[-1], None)
        else:
            raise ViewerError(f"the offline viewer cannot {kind}")

    def commands(self) -> list[bytes]:
        """The scene as meshcat command messages, parents before children, the animation last."""
        out: list[bytes] = []

        def walk(node: _Node) -> None:
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            for child in node.children.values():
                walk(child)

        walk(self.root)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        return static_html_page(self.commands(), title=self.title, caption=self.caption)

    def wait_for_browser(self, timeout=None) -> bool:
        return False

    def close(self) -> None:
        pass


_VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#steadystep-caption {{ position: absolute; left: 8px; bottom: 6px; font: 12px sans-serif; color: #fff;
  text-shadow: 0 0 3px #000; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="steadystep-caption">{caption}</div>
<!-- The meshcat {meshcat_version} viewer (three.js bundle, MIT licence), inlined: this page needs no
     network and no server. -->
<script>
{viewer_js}
</script>
<script type="application/json" id="steadystep-scene">{commands}</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = JSON.parse(document.getElementById("steadystep-scene").textContent);
  commands.forEach(function (b64) {{
    var bytes = atob(b64), data = new Uint8Array(bytes.length);
    for (var i = 0; i < bytes.length; i++) data[i] = bytes.charCodeAt(i);
    viewer.handle_command_bytearray(data);
  }});
  // replay.html#t=1.5 opens the replay paused at t = 1.5 s (record time from its start)
  var seek = /(?:^#|&)t=([0-9]*\\.?[0-9]+)/.exec(window.location.hash);
  if (seek && viewer.animator.actions.length) {{
    viewer.animator.pause();
    viewer.animator.seek(parseFloat(seek[1]));
  }}
  window.steadystepViewer = viewer;
  document.body.setAttribute("data-steadystep-commands", String(commands.length));
}})();
</script>
</body>
</html>
"""


def static_html_page(commands: Sequence[bytes], title: str = "steadystep", caption: str = "") -> str:
    """A self-contained HTML page: meshcat's viewer bundle inlined and the scene's command messages
    (msgpack, as base64 strings) replayed in order when the page loads."""
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():  # would end the inline script early
        viewer_js = viewer_js.replace("</script", "<\\/script")
    blobs = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    return _PAGE.format(
        title=html.escape(title),
        caption=html.escape(caption),
        meshcat_version=getattr(meshcat, "__version__", "0.3.2"),
        viewer_js=viewer_js,
        commands=blobs,
    )
