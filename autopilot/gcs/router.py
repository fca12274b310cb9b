"""Inbound MAVLink on the ground-station link: one registration per message.

Each registration names the message, the service that handles it and whether it changes
the vehicle's state; the signing policy is derived from it (``requires_signature``: with
signing on, an unsigned message that changes state is refused by the link), so a new
state-changing message cannot be forgotten there. ``GroundStation`` binds each service
name to its handler (``Router.bind``) and routes with ``handler_for``; a message that is
not registered reaches no service.

Services: ``params`` (``params.ParamService``), ``ftp`` (``ftp.FtpServer``: read-only, so
it changes nothing), ``missions`` (``mission_protocol.MissionService``; its guided item goes
to the vehicle), ``vehicle`` (``vehicle.VehicleModes``), ``link`` (SETUP_SIGNING: the
runner, which holds the link's key).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True, slots=True)
class Route:
    message: str
    service: str
    changes_state: bool


class Router:
    def __init__(self) -> None:
        self._routes: dict[str, Route] = {}

    def register(self, service: str, *messages: str, changes_state: bool) -> None:
        """``messages`` go to ``service``; ``changes_state``: they need a signature."""
        for name in messages:
            if name in self._routes:
                raise ValueError(f"{name} is already routed to {self._routes[name].service}")
            self._routes[name] = Route(name, service, bool(changes_state))

    def route(self, msg: Any) -> Route | None:
        """The registration of a message (or a message type name), None if it has none."""
        return self._routes.get(msg if isinstance(msg, str) else msg.get_type())

    def messages(self, service: str | None = None) -> frozenset[str]:
        return frozenset(r.message for r in self._routes.values() if service is None or r.service == service)

    @property
    def signed_messages(self) -> frozenset[str]:
        return frozenset(r.message for r in self._routes.values() if r.changes_state)

    def requires_signature(self, msg: Any) -> bool:
        """True for a message (or a message type name) that changes the vehicle's state."""
        route = self.route(msg)
        return route is not None and route.changes_state

    def bind(self, handlers: dict[str, Callable]) -> "BoundRouter":
        return BoundRouter(self, handlers)


class BoundRouter:
    """A ``Router`` with a handler per service (a service without one gets nothing)."""

    def __init__(self, router: Router, handlers: dict[str, Callable]) -> None:
        unknown = set(handlers) - {r.service for r in router._routes.values()}
        if unknown:
            raise ValueError(f"handlers for services nothing is routed to: {sorted(unknown)}")
        self.router = router
        self._handlers = {name: handlers.get(r.service) for name, r in router._routes.items()}

    def handler_for(self, msg: Any) -> Callable | None:
        return self._handlers.get(msg.get_type())


#: The autopilot's inbound messages. A new one: one line here and its service's handler.
INBOUND = Router()
INBOUND.register("params", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", changes_state=False)
INBOUND.register("params", "PARAM_SET", changes_state=True)
INBOUND.register("ftp", "FILE_TRANSFER_PROTOCOL", changes_state=False)
INBOUND.register("missions", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK",
                 "MISSION_REQUEST_PARTIAL_LIST", changes_state=False)
INBOUND.register("missions", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_CLEAR_ALL",
                 "MISSION_SET_CURRENT", "MISSION_WRITE_PARTIAL_LIST", changes_state=True)
INBOUND.register("vehicle", "HEARTBEAT", changes_state=False)
INBOUND.register("vehicle", "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE",
                 "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", changes_state=True)
INBOUND.register("link", "SETUP_SIGNING", changes_state=True)

SIGNED_MESSAGES = INBOUND.signed_messages
requires_signature = INBOUND.requires_signature
