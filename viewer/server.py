"""A meshcat server that listens on the loopback interface only, and its parent-side handle.

meshcat 0.3.2's own server (``python -m meshcat.servers.zmqserver``) binds its ZeroMQ socket to
``tcp://127.0.0.1:<port>`` but starts its web/websocket server with tornado's ``Application.listen(port)``
and no address, which listens on every interface (0.0.0.0 and ::). This module runs the same bridge with
the web server bound to the requested loopback address as well, so nothing it serves is reachable from
another machine.

Run as ``python -m steadystep.viewer.server --host 127.0.0.1``: it prints ``zmq_url=...`` and ``web_url=...``
on stdout, then serves until SIGTERM or SIGINT. :class:`ViewerServer` starts it as a child process.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import ipaddress
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from steadystep.core.errors import ViewerError

LOOPBACK = "127.0.0.1"
START_TIMEOUT_S = 20.0
STOP_TIMEOUT_S = 5.0
PARENT_CHECK_MS = 1000


def loopback_host(host: str) -> str:
    """``host`` as an IPv4 loopback address ("localhost" gives 127.0.0.1); ViewerError for anything else."""
    if host == "localhost":
        return LOOPBACK
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        address = None
    if address is None or address.version != 4 or not address.is_loopback:
        raise ViewerError(
            f"host={host!r}: the viewer server listens on an IPv4 loopback address only (e.g. {LOOPBACK}); "
            "use an SSH tunnel to view it from another machine"
        )
    return str(address)


def _make_bridge(host: str):
    # Imported here so that the parent process (which only needs ViewerServer) never loads tornado.
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge whose tornado application listens on ``self.host`` rather than on all
        interfaces (its ZeroMQ socket already binds to ``self.host``)."""

        def make_app(self):
            app = super().make_app()
            listen_all = app.listen
            address = self.host

            def listen_on_host(port, **kwargs):
                kwargs["address"] = address
                return listen_all(port, **kwargs)

            app.listen = listen_on_host
            return app

    return LoopbackBridge(host=host)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default=LOOPBACK, help="IPv4 loopback address to listen on")
    parser.add_argument("--parent-pid", type=int, help="exit when this process is gone")
    args = parser.parse_args(argv)
    try:
        host = loopback_host(args.host)
    except ViewerError as exc:
        sys.stderr.write(f"{exc}\n")
        return 2

    def stop(signum, frame):
        raise SystemExit(0)

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    bridge = _make_bridge(host)
    sys.stdout.write(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}\n")
    sys.stdout.flush()
    # The parent reads only the two lines above; anything meshcat prints later goes nowhere, so a full
    # pipe can never block the server.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    if args.parent_pid is not None:
        # the server runs in its own session, so it would outlive a parent killed with SIGKILL: watch it
        from tornado.ioloop import PeriodicCallback

        def check_parent() -> None:
            if os.getppid() != args.parent_pid:
                bridge.ioloop.stop()

        PeriodicCallback(check_parent, PARENT_CHECK_MS).start()
    with contextlib.suppress(SystemExit):
        bridge.run()
    return 0


class ViewerServer:
    """A loopback-only meshcat server in a child process (its own session, so a Ctrl-C in a notebook
    does not kill it). ``close()`` stops it; it is also stopped when the interpreter exits."""

    def __init__(self, host: str = LOOPBACK, timeout: float = START_TIMEOUT_S):
        self.host = loopback_host(host)
        env = dict(os.environ)
        project_root = str(Path(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (project_root, env.get("PYTHONPATH", "")) if p)
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115 (closed in close())
        self.proc: subprocess.Popen | None = subprocess.Popen(
            [
                sys.executable,
                "-u",
                "-m",
                "steadystep.viewer.server",
                "--host",
                self.host,
                "--parent-pid",
                str(os.getpid()),
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            start_new_session=True,
        )
        atexit.register(self.close)
        try:
            urls = self._read_urls(timeout)
        except BaseException:
            self.close()
            raise
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    def _read_urls(self, timeout: float) -> dict[str, str]:
        assert self.proc is not None and self.proc.stdout is not None
        deadline = time.monotonic() + timeout
        urls: dict[str, str] = {}
        buffer = b""
        fd = self.proc.stdout.fileno()
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ViewerError(f"the meshcat server did not start within {timeout:g} s")
            ready, _, _ = select.select([fd], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                self.proc.wait(timeout=STOP_TIMEOUT_S)
                self._stderr.seek(0)
                tail = self._stderr.read().decode("utf-8", "replace").strip().splitlines()[-1:]
                raise ViewerError(
                    f"the meshcat server exited with code {self.proc.returncode}"
                    + (f": {tail[0]}" if tail else "")
                )
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
        return urls

    def close(self) -> None:
        """Stop the server (SIGTERM, then SIGKILL after a few seconds) and reap it. Idempotent."""
        proc, self.proc = self.proc, None
        atexit.unregister(self.close)
        if proc is None:
            return
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
        self._stderr.close()

    def __enter__(self) -> ViewerServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


if __name__ == "__main__":
    raise SystemExit(main())
