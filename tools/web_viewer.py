"""The Rerun web viewer for ``usv run --viewer web`` and ``usv review RECORDING --web``.

A run on a headless computer (a boat, a server) is watched from a laptop's browser:
``drivers.rerun_sink.WebViewerServer`` serves the viewer that ships in rerun-sdk on
``WEB_PORT`` (HTTP, default 9090) and the data on ``GRPC_PORT`` (default 9876), on all
interfaces. The browser needs both ports: open the printed URL on that computer, or from
another one with the computer's name in it, or through ``ssh -L`` of both ports.
"""

from __future__ import annotations

import socket
import sys
from pathlib import Path
from typing import Sequence

from drivers.rerun_sink import DEFAULT_SERVE_GRPC_PORT, DEFAULT_WEB_PORT, WebViewerServer


def ports(values: Sequence[str], what: str,
          defaults: tuple[int, int] = (DEFAULT_WEB_PORT, DEFAULT_SERVE_GRPC_PORT)) -> tuple[int, int]:
    """``[]``, ``[WEB_PORT]`` or ``[WEB_PORT, GRPC_PORT]`` -> the two ports (``defaults``:
    9090, 9876; ``usv run`` gives its instance's, + 10 N)."""
    if len(values) > 2:
        raise ValueError(f"{what} takes at most WEB_PORT GRPC_PORT, got {' '.join(values)}")
    out = []
    for v, default in zip((*values, None, None), defaults):
        if v is None:
            out.append(default)
            continue
        try:
            port = int(v)
        except ValueError:
            raise ValueError(f"{what}: a port is a number, got {v!r}") from None
        if not 1 <= port <= 65535:
            raise ValueError(f"{what}: a port is in 1..65535, got {v!r}")
        out.append(port)
    return out[0], out[1]


def announce(server: WebViewerServer, prog: str) -> None:
    """Print where to open the viewer: here, and from another computer (and, for a server
    left running, how to stop it)."""
    host = socket.gethostname()
    left = f" (left running: stop it with kill -- -{server.process.pid})" if server.detached else ""
    print(f"{prog}: web viewer at {server.url('localhost')}{left}", file=sys.stderr)
    print(f"{prog}:   from another computer: {server.url(host)} (or ssh -L {server.web_port}:localhost:"
          f"{server.web_port} -L {server.grpc_port}:localhost:{server.grpc_port} {host}, then the first address)",
          file=sys.stderr, flush=True)


def serve(paths: Sequence[Path], web_values: Sequence[str], prog: str, *, detach: bool = False,
          log: Path | None = None,
          default_ports: tuple[int, int] = (DEFAULT_WEB_PORT, DEFAULT_SERVE_GRPC_PORT)) -> WebViewerServer:
    """Start the server (files, or none for a live run) and print its URLs."""
    web, grpc = ports(web_values, "--web" if prog.endswith("review") else "--viewer web", default_ports)
    server = WebViewerServer(paths, web_port=web, grpc_port=grpc, detach=detach, log=log)
    announce(server, prog)
    return server
