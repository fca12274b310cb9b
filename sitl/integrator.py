"""Fourth-order Runge-Kutta with the input held over the step (zero-order hold).

One formula, unrolled per state length: the step for ``n`` states is generated from the
template below (plain float arithmetic, each component exactly
``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` with the stages ``x + h/2 k1``, ``x + h/2 k2``,
``x + h k3``); unrolled, a 6-state step costs a third of the loop version's overhead. The
hull's 6-state step is that text written out as ``sitl/rk4_6.py`` (so that the compiled
build compiles it; ``python -m sitl.integrator`` rewrites it, a test checks it is
current); other lengths are generated at first use.
"""

from __future__ import annotations

from functools import cache
from typing import Callable, Optional, Sequence

from . import rk4_6

#: ``f(t, x) -> x_dot``, lists of floats
Derivative = Callable[[float, list[float]], list[float]]

_TEMPLATE = """
def step(f: Derivative, t: float, x: list[float], h: float, k1: Optional[list[float]] = None) -> list[float]:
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

_HEADER = '''"""The RK4 step of ``sitl.integrator`` for 6 states (the hull's), generated from its
template by ``python -m sitl.integrator``: do not edit (a test checks it is current)."""

from __future__ import annotations

from typing import Callable, Optional

Derivative = Callable[[float, list[float]], list[float]]
'''


def source(n: int) -> str:
    """The text of the RK4 step for ``n`` states (the template unrolled)."""
    def names(p: str) -> list[str]:
        return [f"{p}{i}" for i in range(n)]

    x, a, b, c, d = (names(p) for p in "xabcd")
    tup = lambda v: ", ".join(v) + ("," if n == 1 else "")  # noqa: E731
    return _TEMPLATE.format(
        xs=tup(x), as_=tup(a), bs=tup(b), cs=tup(c), ds=tup(d),
        x2=", ".join(f"{x[i]} + hh * {a[i]}" for i in range(n)),
        x3=", ".join(f"{x[i]} + hh * {b[i]}" for i in range(n)),
        x4=", ".join(f"{x[i]} + h * {c[i]}" for i in range(n)),
        out=", ".join(f"{x[i]} + h6 * ({a[i]} + 2.0 * {b[i]} + 2.0 * {c[i]} + {d[i]})" for i in range(n)))


def module_source() -> str:
    """The text of ``sitl/rk4_6.py``."""
    return _HEADER + "\n" + source(6)


def generated(n: int) -> Callable:
    """The RK4 step for ``n`` states, compiled from ``source(n)`` now."""
    scope: dict = {"Derivative": Derivative, "Optional": Optional}
    exec(compile(source(n), f"<rk4 step, {n} states>", "exec"), scope)
    return scope["step"]


@cache
def _unrolled(n: int) -> Callable:
    """The RK4 step for ``n`` states: ``rk4_6.step`` for 6, else ``generated(n)``."""
    return rk4_6.step if n == 6 else generated(n)


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float,
             k1: Optional[list[float]] = None) -> list[float]:
    """One classical RK4 step of ``x_dot = f(t, x)`` from ``t`` to ``t + h``; ``k1`` is
    ``f(t, x)`` when the caller already has it."""
    return _unrolled(len(x))(f, t, list(x), h, k1)


def rk4_hold(f: Derivative, t: float, x: Sequence[float], period: float, substeps: int = 1,
             k1: Optional[list[float]] = None) -> list[float]:
    """Advance over one control ``period`` in ``substeps`` RK4 steps, the input held;
    ``k1`` is ``f(t, x)`` when the caller already has it."""
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    h = period / substeps
    y = list(x)
    if len(y) == 6:  # the hull's: a direct (C, when compiled) call; 4-5 % of a compiled run
        for i in range(substeps):
            y = rk4_6.step(f, t + i * h, y, h, k1 if i == 0 else None)
        return y
    step = _unrolled(len(y))
    for i in range(substeps):
        y = step(f, t + i * h, y, h, k1 if i == 0 else None)
    return y


if __name__ == "__main__":  # rewrite sitl/rk4_6.py from the template
    from pathlib import Path

    Path(__file__).with_name("rk4_6.py").write_text(module_source())
