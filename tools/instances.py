"""Which instance a ``usv run`` takes (``core.instance``: every port + 10 N), and its claim.

``claim(n, needs)`` holds instance ``n`` for the run: a listening TCP socket on the
instance's claim port (127.0.0.1:54709 + 10 N), kept open until ``close()`` (the operating
system releases it when the process ends, also on ``kill -9``), so that two runs started at
the same moment never take the same instance. The instance's ports the run will bind
(``needs``: the navigation link, the CAN relay, the web viewer's) must be free as well.
``claim(None, needs)`` takes the first free instance from 0 up: the default of ``usv run``,
so a second run on a machine gets instance 1 and says so.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass, field

from core.instance import LOOPBACK, MAX_INSTANCE, Instance


class InstanceTaken(OSError):
    """The instance asked for (``--instance N``) is in use; the message names the port."""


@dataclass
class InstanceClaim:
    """A run's hold on its instance (a context manager; ``close()`` is idempotent)."""

    instance: Instance
    skipped: dict[int, str] = field(default_factory=dict)  # instances passed over, and why
    _sock: socket.socket | None = None

    def close(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()

    def __enter__(self) -> "InstanceClaim":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _bound(kind: int, host: str, port: int) -> str | None:
    """None if ``port`` can be bound on ``host`` now (``kind`` SOCK_STREAM or SOCK_DGRAM),
    else why not."""
    with socket.socket(socket.AF_INET, kind) as sock:
        if kind == socket.SOCK_STREAM:
            sock.setsockopt(
                socket.SOL_SOCKET, socket.SO_REUSEADDR, 1
            )  # a closed run's TIME_WAIT is not a user
        try:
            sock.bind((host, port))
        except OSError as exc:
            return exc.strerror or str(exc)
    return None


def _hold(port: int) -> socket.socket | str:
    """A listening socket on 127.0.0.1:``port`` (no SO_REUSEADDR: exclusive), or why not."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind((LOOPBACK, port))
        sock.listen(1)
    except OSError as exc:
        sock.close()
        return exc.strerror or str(exc)
    return sock


def _problem(inst: Instance, needs: tuple[str, ...]) -> tuple[socket.socket | None, str | None]:
    """Hold ``inst``'s claim and check the ports in ``needs`` (names of ``Instance.ports``)."""
    held = _hold(inst.claim_port)
    if isinstance(held, str):
        return (
            None,
            f"its claim port TCP {LOOPBACK}:{inst.claim_port} is in use ({held}: another usv run?)",
        )
    ports = inst.ports()
    for name in needs:
        kind, host = {
            "navigation": (socket.SOCK_DGRAM, LOOPBACK),
            "can_relay": (socket.SOCK_STREAM, LOOPBACK),
            "web": (socket.SOCK_STREAM, "0.0.0.0"),
            "grpc": (socket.SOCK_STREAM, "0.0.0.0"),
        }[name]
        why = _bound(kind, host, ports[name])
        if why is not None:
            held.close()
            proto = "UDP" if kind == socket.SOCK_DGRAM else "TCP"
            return (
                None,
                f"its {name.replace('_', ' ')} port {proto} {host}:{ports[name]} is in use ({why})",
            )
    return held, None


def claim(n: int | None, needs: tuple[str, ...] = ("navigation",)) -> InstanceClaim:
    """Instance ``n`` held for the run (``InstanceTaken`` if it is in use), or with ``None``
    the first free one (module doc)."""
    if n is not None:
        inst = Instance(n)
        sock, why = _problem(inst, needs)
        if sock is None:
            raise InstanceTaken(f"--instance {n}: {why}; leave out --instance to take a free one")
        return InstanceClaim(inst, _sock=sock)
    skipped: dict[int, str] = {}
    for k in range(MAX_INSTANCE + 1):
        inst = Instance(k)
        sock, why = _problem(inst, needs)
        if sock is not None:
            return InstanceClaim(inst, skipped, _sock=sock)
        skipped[k] = why or ""
    raise InstanceTaken(f"no free instance from 0 to {MAX_INSTANCE} (instance 0: {skipped[0]})")
