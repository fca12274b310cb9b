"""Environment components: each returns body-frame disturbance forces ``(d_u, d_v, d_r)``.

An environment is pluggable: the hull asks ``forces_body(t, state)`` at every
Runge-Kutta stage, and ``advance(t, dt)`` is called once per control period for
components with their own (stochastic) state. A component with a ``current_ned(t)``
method (the ocean current) is not a force: the hull uses the velocity relative to it.
``Sum`` adds components.
"""

from __future__ import annotations

from typing import Protocol, Sequence


class Environment(Protocol):
    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        """Body-frame generalised disturbance ``(d_u [N], d_v [N], d_r [N m])``."""
        ...

    def advance(self, t_s: float, dt_s: float) -> None:
        """Move internal (e.g. Gauss-Markov) states from ``t_s`` to ``t_s + dt_s``."""
        ...

    def bound(self) -> tuple[float, float, float]:
        """A bound on ``|d_u|, |d_v|, |d_r|`` (for robust gain rules and plots)."""
        ...


class Calm:
    """No disturbance."""

    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)

    def advance(self, t_s: float, dt_s: float) -> None:
        pass

    def bound(self) -> tuple[float, float, float]:
        return (0.0, 0.0, 0.0)


class Sum:
    """The sum of several environment components (forces add; currents add)."""

    def __init__(self, parts: Sequence[Environment]) -> None:
        self.parts = tuple(parts)
        self._currents = tuple(p.current_ned for p in self.parts if hasattr(p, "current_ned"))
        if self._currents:
            self.current_ned = self._current_ned

    def _current_ned(self, t_s: float) -> tuple[float, float]:
        n = e = 0.0
        for f in self._currents:
            a, b = f(t_s)
            n += a
            e += b
        return (n, e)

    def forces_body(self, t_s: float, state: Sequence[float]) -> tuple[float, float, float]:
        du = dv = dr = 0.0
        for p in self.parts:
            a, b, c = p.forces_body(t_s, state)
            du += a
            dv += b
            dr += c
        return (du, dv, dr)

    def advance(self, t_s: float, dt_s: float) -> None:
        for p in self.parts:
            p.advance(t_s, dt_s)

    def bound(self) -> tuple[float, float, float]:
        b = [p.bound() for p in self.parts]
        return (sum(x[0] for x in b), sum(x[1] for x in b), sum(x[2] for x in b))
