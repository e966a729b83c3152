"""A meshcat server bound to 127.0.0.1 only, run in a background thread of this process.

meshcat's own server listens on every interface; here both its web server and its ZeroMQ
socket are bound to the loopback address. The web port is the default (7000), the next free one
after it (said plainly), any free one (0), or exactly the one asked for (an InputError if taken).
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import io
import logging
import queue
import socket
import threading
from typing import Any

import meshcat
import zmq
from meshcat.servers.zmqserver import ZMQWebSocketBridge

from wmm.errors import InputError

LOCALHOST = "127.0.0.1"
DEFAULT_PORT = 7000
PORT_SEARCH = 100
"""How many ports after the default are tried when it is taken."""


def choose_port(port: int | None) -> tuple[int, str | None]:
    """The web port to use and a sentence saying why, if it is not the one asked for.

    ``None``: the default port or the next free one after it; ``0``: any free port; a number:
    exactly that port, or an InputError if it is taken.
    """
    if port is not None and not 0 <= port < 65536:
        raise InputError(f"port must be between 1 and 65535, got {port}")
    if port is not None:
        if port and not _port_is_free(port):
            raise InputError(f"port {port} on {LOCALHOST} is taken (another viewer?); "
                             "choose another with --port, or omit --port to use a free one")
        return port or _any_free_port(), None
    for candidate in range(DEFAULT_PORT, DEFAULT_PORT + PORT_SEARCH):
        if _port_is_free(candidate):
            note = None if candidate == DEFAULT_PORT else (
                f"port {DEFAULT_PORT} is taken; using port {candidate}")
            return candidate, note
    raise InputError(f"ports {DEFAULT_PORT}-{DEFAULT_PORT + PORT_SEARCH - 1} on {LOCALHOST} "
                     "are all taken; choose one with --port")


def _port_is_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as tornado binds
        try:
            probe.bind((LOCALHOST, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                return False
            raise
    return True


def _any_free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((LOCALHOST, 0))
        return int(probe.getsockname()[1])


class _LocalBridge(ZMQWebSocketBridge):
    """meshcat's server with its web server and ZeroMQ socket bound to 127.0.0.1 only."""

    http_server: Any = None

    def make_app(self):
        app = super().make_app()
        listen = app.listen

        def listen_locally(port: int, **kwargs: Any) -> Any:
            self.http_server = listen(port, address=LOCALHOST, **kwargs)
            return self.http_server

        app.listen = listen_locally
        return app

    def setup_zmq(self, url: str):
        zmq_socket, stream, _ = super().setup_zmq(url)
        return zmq_socket, stream, zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)

    def shutdown(self) -> None:
        """Stop serving (call on the server's own event loop)."""
        self.http_server.stop()
        for websocket in list(self.websocket_pool):
            websocket.close()
        self.zmq_stream.close(linger=0)
        self.ioloop.stop()


class MeshcatServer:
    """A meshcat server on 127.0.0.1 in a background thread, and a client connected to it."""

    def __init__(self, port: int | None = None):
        logging.getLogger("tornado.access").setLevel(logging.WARNING)  # no request log
        chosen, self.note = choose_port(port)
        started: queue.Queue[_LocalBridge | BaseException] = queue.Queue()
        self._thread = threading.Thread(target=self._serve, args=(chosen, started),
                                        name="meshcat-server", daemon=True)
        self._thread.start()
        bridge = started.get(timeout=30)
        if isinstance(bridge, BaseException):
            raise bridge
        self._bridge = bridge
        self.port, self.url = chosen, bridge.web_url
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its own URL banner
            self.visualizer = meshcat.Visualizer(zmq_url=bridge.zmq_url)

    @staticmethod
    def _serve(port: int, started: queue.Queue) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            bridge = _LocalBridge(zmq_url=f"tcp://{LOCALHOST}:*", host=LOCALHOST, port=port)
        except BaseException as exc:  # reported to the starting thread
            started.put(exc)
            return
        started.put(bridge)
        bridge.run()
        loop.close()

    def close(self) -> None:
        """Stop the server; the browser keeps showing the last scene."""
        self.visualizer.window.zmq_socket.close(linger=0)
        self._bridge.ioloop.add_callback(self._bridge.shutdown)
        self._thread.join(timeout=10)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
