"""CyberShip II (core/vessels/cybership2.toml) against its source, Skjetne, Smogeli and Fossen
(2004), "Modeling, identification and adaptive maneuvering of CyberShip II": the source gives
the model's coefficients (no manoeuvre figures), so the check is the equations themselves.
The plant's right-hand side must equal ``M nu_dot = tau - C(nu) nu - D(nu) nu`` written out
from the source's table at any state."""

import numpy as np
import pytest

from core.vessel import load_vessel
from sitl.dynamics import Hull

# the source's figures (Skjetne et al. 2004, Table of M and the hydrodynamic derivatives)
M = np.array([[25.8, 0.0, 0.0], [0.0, 33.8, 1.0948], [0.0, 1.0948, 2.76]])
X_u, X_uu, X_uuu = -0.72253, -1.32742, -5.86643
Y_v, Y_vv, Y_rv, Y_r, Y_vr, Y_rr = -0.88965, -36.47287, -0.805, -7.250, -0.845, -3.450
N_v, N_vv, N_rv, N_r, N_vr, N_rr = 0.03130, 3.95645, 0.130, -1.900, 0.080, -0.750


def source_rates(u: float, v: float, r: float, tau_u: float, tau_r: float) -> np.ndarray:
    """(u_dot, v_dot, r_dot) of the source's model."""
    m11, m22, m23 = M[0, 0], M[1, 1], M[1, 2]
    c = np.array(
        [[0.0, 0.0, -m22 * v - m23 * r], [0.0, 0.0, m11 * u], [m22 * v + m23 * r, -m11 * u, 0.0]]
    )
    d11 = -X_u - X_uu * abs(u) - X_uuu * u * u
    d22 = -Y_v - Y_vv * abs(v) - Y_rv * abs(r)
    d23 = -Y_r - Y_vr * abs(v) - Y_rr * abs(r)
    d32 = -N_v - N_vv * abs(v) - N_rv * abs(r)
    d33 = -N_r - N_vr * abs(v) - N_rr * abs(r)
    d = np.array([[d11, 0.0, 0.0], [0.0, d22, d23], [0.0, d32, d33]])
    nu = np.array([u, v, r])
    return np.linalg.solve(M, np.array([tau_u, 0.0, tau_r]) - c @ nu - d @ nu)


def test_the_plant_is_the_source_model():
    hull = Hull(load_vessel("cybership2"))
    rng = np.random.default_rng(7)
    for u, v, r, tau_u, tau_r in rng.uniform(
        [-0.5, -0.3, -0.5, -5, -0.5], [1.2, 0.3, 0.5, 8, 0.5], (200, 5)
    ):
        got = hull.derivative(0.0, [0.0, 0.0, 0.3, u, v, r], tau_u, tau_r)[3:]
        assert got == pytest.approx(
            source_rates(u, v, r, tau_u, tau_r), rel=1e-6, abs=1e-6
        )  # the file rounds X_uuu / X_u to 8.1193
