"""Angles: the one wrap into ``(-pi, pi]`` that the estimator, the guidance and the
simulated sensors share."""

from __future__ import annotations

import math

_TAU = 2.0 * math.pi


def wrap_pi(a_rad: float) -> float:
    """``a`` wrapped into ``(-pi, pi]`` (``-pi`` itself becomes ``pi``)."""
    w = math.remainder(a_rad, _TAU)
    return math.pi if w <= -math.pi else w
