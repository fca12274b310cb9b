"""The Gaussian RBF network of eq (5) used with the minimum-learning-parameter method.

The MLP laws (18)-(19), (30)-(31) only ever need ``Theta(z)^T Theta(z)``, the squared norm
of the hidden-layer vector, for ``z = [u, v, r]``. Errata row 7: the paper gives no
centres, widths or node count. Here the centres form a tensor-product grid (one list of
centres per input) and each node has a diagonal Gaussian
``theta_i(z) = exp(-sum_k (z_k - c_ik)^2 / b_k^2)``; then

    Theta^T Theta = prod_k sum_j exp(-2 (z_k - c_kj)^2 / b_k^2)

exactly, so a grid of ``n_u * n_v * n_r`` nodes costs ``n_u + n_v + n_r`` exponentials.
"""

from __future__ import annotations

from math import exp
from dataclasses import dataclass
from typing import Callable

import numpy as np

from core.fields import Param, check_fields, spec
from core.native import python_class


def _grid(lo: float, hi: float, n: int) -> tuple[float, ...]:
    if n == 1:
        return ((lo + hi) / 2.0,)
    return tuple(lo + (hi - lo) * i / (n - 1) for i in range(n))


@python_class
@dataclass(frozen=True, slots=True)
class GaussianGrid:
    """Centres per input and widths per input; defaults cover the paper circle's range
    (``u`` up to about 10 m/s, sway of a few m/s, yaw rates of a few tenths of rad/s)."""

    centres_u: tuple[float, ...] = spec(_grid(-2.0, 12.0, 8), "m/s", "RBF node centres in u (errata row 7)",
                                        nonempty=True, not_param="configuration file only ([controller.asmc] "
                                        "rbf); a list, and moving centres changes what theta_hat means")
    centres_v: tuple[float, ...] = spec(_grid(-8.0, 8.0, 5), "m/s", "RBF node centres in v (errata row 7)",
                                        nonempty=True, not_param="configuration file only ([controller.asmc] rbf)")
    centres_r: tuple[float, ...] = spec(_grid(-0.6, 0.6, 5), "rad/s", "RBF node centres in r (errata row 7)",
                                        nonempty=True, not_param="configuration file only ([controller.asmc] rbf)")
    width_u: float = spec(2.0, "m/s", "RBF node width in u (errata row 7); centres are configuration-file only",
                          gt=0.0, param=Param("RBF_W_U", 0.01, 100.0))
    width_v: float = spec(4.0, "m/s", "RBF node width in v (errata row 7); centres are configuration-file only",
                          gt=0.0, param=Param("RBF_W_V", 0.01, 100.0))
    width_r: float = spec(0.3, "rad/s", "RBF node width in r (errata row 7); centres are configuration-file only",
                          gt=0.0, param=Param("RBF_W_R", 0.001, 10.0))

    def __post_init__(self) -> None:
        check_fields(self, "rbf")
        for name in ("width_u", "width_v", "width_r"):  # the law divides by the square
            w = getattr(self, name)
            if not w * w > 0.0:
                raise ValueError(f"rbf: {name} must be > 0 with a square above zero, got {w!r}")

    @property
    def n_nodes(self) -> int:
        return len(self.centres_u) * len(self.centres_v) * len(self.centres_r)

    def sq_norm(self, u: float, v: float, r: float) -> float:
        """``Theta(z)^T Theta(z)`` for ``z = [u, v, r]`` (separable, exact)."""
        return self.sq_norm_function()(u, v, r)

    def sq_norm_function(self) -> Callable[[float, float, float], float]:
        """``sq_norm`` with this grid's width constants ``-2/b^2`` formed once (the same
        values, so the same results): for a controller calling it every step."""
        return _sq_norm_function(-2.0 / (self.width_u * self.width_u), -2.0 / (self.width_v * self.width_v),
                                 -2.0 / (self.width_r * self.width_r), self.centres_u, self.centres_v,
                                 self.centres_r)

    def features(self, u: float, v: float, r: float) -> np.ndarray:
        """The full hidden-layer vector ``Theta(z)`` (for inspection and tests)."""
        cu, cv, cr = (np.asarray(c, dtype=float) for c in (self.centres_u, self.centres_v, self.centres_r))
        gu = np.exp(-((u - cu) ** 2) / self.width_u**2)
        gv = np.exp(-((v - cv) ** 2) / self.width_v**2)
        gr = np.exp(-((r - cr) ** 2) / self.width_r**2)
        return np.einsum("i,j,k->ijk", gu, gv, gr).ravel()


def _sq_norm_function(ku: float, kv: float, kr: float, centres_u: tuple[float, ...], centres_v: tuple[float, ...],
                      centres_r: tuple[float, ...]) -> Callable[[float, float, float], float]:
    """``GaussianGrid.sq_norm_function``'s closure (a module-level factory: the compiled
    build makes closures of plain functions only)."""

    def sq_norm(u: float, v: float, r: float) -> float:
        su = 0.0
        for c in centres_u:
            du = u - c
            su += exp(ku * du * du)
        sv = 0.0
        for c in centres_v:
            dv = v - c
            sv += exp(kv * dv * dv)
        sr = 0.0
        for c in centres_r:
            dr = r - c
            sr += exp(kr * dr * dr)
        return su * sv * sr

    return sq_norm
