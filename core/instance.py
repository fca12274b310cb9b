"""A run's ports: instance ``N`` offsets every one of them by ``10 N``, as ArduPilot's SITL
does (``sim_vehicle.py -I N``: 5760 + 10 N, 14550 + 10 N, ...), so that runs on one machine
never reach each other's links.

=================  ========  =====================================================
port (instance 0)  protocol  what listens there
=================  ========  =====================================================
14550              UDP       the ground station (the autopilot sends: ``udpout``)
14555              UDP       the autopilot's navigation link (the SITL sends to it)
54701              TCP       the CAN relay (python-can-remote), ``--can relay``
54702              UDP       the CAN bus on multicast group ``239.255.76.1``,
                             ``--can multicast`` (loopback only)
54709              TCP       held by ``usv run`` for the whole run: the instance's claim
9090, 9876         TCP       ``--viewer web``: the web viewer (HTTP) and its gRPC server;
                             9876 also ``--viewer spawn``'s viewer
=================  ========  =====================================================

The offsets within a block of ten differ between kinds (0, 5 / 1, 2, 9 / 0, 6), so no port
of one instance is a port of another for instances 0 to :data:`MAX_INSTANCE`. This module
holds only the numbers; ``tools.instances`` claims them.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the highest instance number (ports stay below 65536 and apart)
MAX_INSTANCE = 99
LOOPBACK = "127.0.0.1"
#: the multicast group of the CAN bus (``--can multicast``); the port tells the runs apart
CAN_MULTICAST_GROUP = "239.255.76.1"

_GCS, _NAVIGATION = 14550, 14555
_CAN_RELAY, _CAN_MULTICAST, _CLAIM = 54701, 54702, 54709
_WEB, _GRPC = 9090, 9876


def check_instance(n: object, flag: str = "--instance") -> int:
    """``n`` if it is an instance number (an integer in [0, MAX_INSTANCE]); else a
    ``ValueError`` naming ``flag`` and the value."""
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_INSTANCE:
        raise ValueError(f"{flag} must be an integer in [0, {MAX_INSTANCE}], got {n!r}")
    return n


@dataclass(frozen=True)
class Instance:
    """The ports of instance ``n`` (module doc)."""

    n: int = 0

    def __post_init__(self) -> None:
        check_instance(self.n)

    @property
    def offset(self) -> int:
        return 10 * self.n

    @property
    def gcs_port(self) -> int:
        return _GCS + self.offset

    @property
    def navigation_port(self) -> int:
        return _NAVIGATION + self.offset

    @property
    def can_relay_port(self) -> int:
        return _CAN_RELAY + self.offset

    @property
    def can_multicast_port(self) -> int:
        return _CAN_MULTICAST + self.offset

    @property
    def claim_port(self) -> int:
        return _CLAIM + self.offset

    @property
    def web_port(self) -> int:
        return _WEB + self.offset

    @property
    def grpc_port(self) -> int:
        return _GRPC + self.offset

    @property
    def gcs_url(self) -> str:
        """Where the autopilot sends its ground-station link (a GCS listens there)."""
        return f"udpout:{LOOPBACK}:{self.gcs_port}"

    def navigation_url(self, listening: bool) -> str:
        """The navigation link: the autopilot listens (``udpin``), the SITL sends (``udpout``)."""
        return f"{'udpin' if listening else 'udpout'}:{LOOPBACK}:{self.navigation_port}"

    @property
    def can_relay_url(self) -> str:
        return f"ws://{LOOPBACK}:{self.can_relay_port}/"

    @property
    def can_multicast_channel(self) -> str:
        return f"{CAN_MULTICAST_GROUP}:{self.can_multicast_port}"

    def can_channel(self, interface: str) -> str | None:
        """This instance's CAN channel for a python-can interface (None: the interface has none of ours)."""
        return {"remote": self.can_relay_url, "udp_multicast": self.can_multicast_channel}.get(
            interface
        )

    def ports(self) -> dict[str, int]:
        """Every port by name (for messages and tests)."""
        return {
            "gcs": self.gcs_port,
            "navigation": self.navigation_port,
            "can_relay": self.can_relay_port,
            "can_multicast": self.can_multicast_port,
            "claim": self.claim_port,
            "web": self.web_port,
            "grpc": self.grpc_port,
        }
