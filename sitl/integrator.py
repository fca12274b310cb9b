"""Fourth-order Runge-Kutta with the input held over the step (zero-order hold).

One formula, unrolled per state length: the step for ``n`` states is generated once from
the template below (plain float arithmetic, each component exactly
``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` with the stages ``x + h/2 k1``, ``x + h/2 k2``,
``x + h k3``); unrolled, a 6-state step costs a third of the loop version's overhead.
"""

from __future__ import annotations

from functools import cache
from typing import Callable, Sequence

Derivative = Callable[[float, Sequence[float]], Sequence[float]]

_TEMPLATE = """
def step(f, t, x, h, k1=None):
    if k1 is None:
        k1 = f(t, x)
    hh = 0.5 * h
    th = t + hh
    {xs} = x
    {as_} = k1
    {bs} = f(th, [{x2}])
    {cs} = f(th, [{x3}])
    {ds} = f(t + h, [{x4}])
    h6 = h / 6.0
    return [{out}]
"""


@cache
def _unrolled(n: int) -> Callable:
    """The RK4 step for ``n`` states, generated from ``_TEMPLATE``."""
    def names(p: str) -> list[str]:
        return [f"{p}{i}" for i in range(n)]

    x, a, b, c, d = (names(p) for p in "xabcd")
    tup = lambda v: ", ".join(v) + ("," if n == 1 else "")  # noqa: E731
    src = _TEMPLATE.format(
        xs=tup(x), as_=tup(a), bs=tup(b), cs=tup(c), ds=tup(d),
        x2=", ".join(f"{x[i]} + hh * {a[i]}" for i in range(n)),
        x3=", ".join(f"{x[i]} + hh * {b[i]}" for i in range(n)),
        x4=", ".join(f"{x[i]} + h * {c[i]}" for i in range(n)),
        out=", ".join(f"{x[i]} + h6 * ({a[i]} + 2.0 * {b[i]} + 2.0 * {c[i]} + {d[i]})" for i in range(n)))
    scope: dict = {}
    exec(compile(src, f"<rk4 step, {n} states>", "exec"), scope)
    return scope["step"]


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float,
             k1: Sequence[float] | None = None) -> list[float]:
    """One classical RK4 step of ``x_dot = f(t, x)`` from ``t`` to ``t + h``; ``k1`` is
    ``f(t, x)`` when the caller already has it."""
    return _unrolled(len(x))(f, t, x, h, k1)


def rk4_hold(f: Derivative, t: float, x: Sequence[float], period: float, substeps: int = 1,
             k1: Sequence[float] | None = None) -> list[float]:
    """Advance over one control ``period`` in ``substeps`` RK4 steps, the input held;
    ``k1`` is ``f(t, x)`` when the caller already has it."""
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    h = period / substeps
    step = _unrolled(len(x))
    y = list(x)
    for i in range(substeps):
        y = step(f, t + i * h, y, h, k1 if i == 0 else None)
    return y
