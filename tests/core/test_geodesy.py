"""WGS-84 conversions: round trips, independent distance checks, 1e-7 degree quantisation."""

from __future__ import annotations

import dataclasses
import math
import random

import pytest

from core.geodesy import (
    A_M,
    E2,
    F,
    Home,
    ecef_from_geodetic,
    geodetic_from_ecef,
    geodetic_from_ned,
    ned_from_geodetic,
)

LATITUDES_DEG = (0.0, 45.0, 63.4305, -33.0, 89.9)
HOMES = [Home(lat, lon, h) for lat, lon, h in ((0.0, 0.0, 0.0), (45.0, -73.5, 120.0),
                                                 (63.4305, 10.3951, 0.0), (-33.0, 151.2, 3.0),
                                                 (89.9, 20.0, 0.0))]


# --- independent references (written here, not shared with the module) -------------------

def vincenty_inverse(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> tuple[float, float]:
    """Geodesic distance [m] and initial azimuth [rad] on WGS-84 (Vincenty 1975, Survey
    Review 23(176), the inverse formula)."""
    b = A_M * (1.0 - F)
    big_l = math.radians(lon2_deg - lon1_deg)
    u1 = math.atan((1.0 - F) * math.tan(math.radians(lat1_deg)))
    u2 = math.atan((1.0 - F) * math.tan(math.radians(lat2_deg)))
    su1, cu1, su2, cu2 = math.sin(u1), math.cos(u1), math.sin(u2), math.cos(u2)
    lam = big_l
    for _ in range(200):
        sl, cl = math.sin(lam), math.cos(lam)
        s_sig = math.hypot(cu2 * sl, cu1 * su2 - su1 * cu2 * cl)
        if s_sig == 0.0:
            return 0.0, 0.0
        c_sig = su1 * su2 + cu1 * cu2 * cl
        sig = math.atan2(s_sig, c_sig)
        s_alpha = cu1 * cu2 * sl / s_sig
        c2_alpha = 1.0 - s_alpha * s_alpha
        c2_sm = c_sig - 2.0 * su1 * su2 / c2_alpha if c2_alpha != 0.0 else 0.0
        c = F / 16.0 * c2_alpha * (4.0 + F * (4.0 - 3.0 * c2_alpha))
        lam_prev = lam
        lam = big_l + (1.0 - c) * F * s_alpha * (sig + c * s_sig * (c2_sm + c * c_sig * (-1.0 + 2.0 * c2_sm * c2_sm)))
        if abs(lam - lam_prev) < 1e-14:
            break
    u_sq = c2_alpha * (A_M * A_M - b * b) / (b * b)
    big_a = 1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)))
    big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)))
    d_sig = big_b * s_sig * (c2_sm + big_b / 4.0 * (c_sig * (-1.0 + 2.0 * c2_sm * c2_sm)
                                                  - big_b / 6.0 * c2_sm * (-3.0 + 4.0 * s_sig * s_sig)
                                                  * (-3.0 + 4.0 * c2_sm * c2_sm)))
    s_m = b * big_a * (sig - d_sig)
    az = math.atan2(cu2 * math.sin(lam), cu1 * su2 - su1 * cu2 * math.cos(lam))
    return s_m, az


def meridian_radius_m(lat_deg: float) -> float:
    """``M = a (1 - e2) / (1 - e2 sin^2 phi)^(3/2)``."""
    s = math.sin(math.radians(lat_deg))
    return A_M * (1.0 - E2) / (1.0 - E2 * s * s) ** 1.5


def meridian_arc_m(lat1_deg: float, lat2_deg: float, n: int = 200) -> float:
    """Meridian arc length by Simpson's rule on ``M(phi) dphi``."""
    h = math.radians(lat2_deg - lat1_deg) / n
    total = meridian_radius_m(lat1_deg) + meridian_radius_m(lat2_deg)
    for i in range(1, n):
        total += (4 if i % 2 else 2) * meridian_radius_m(lat1_deg + math.degrees(i * h))
    return total * h / 3.0


def _bisect(f, lo: float, hi: float, iters: int = 100) -> float:
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


# --- Home ---------------------------------------------------------------------------------

@pytest.mark.parametrize("args", [(90.1, 0.0), (-91.0, 0.0), (0.0, 180.5), (0.0, -181.0),
                                  (math.nan, 0.0), (0.0, math.inf), (0.0, 0.0, math.nan), (True, 0.0)])
def test_home_rejects_invalid(args):
    with pytest.raises(ValueError):
        Home(*args)


def test_home_accepts_limits_and_is_frozen():
    for args in ((90.0, 180.0), (-90.0, -180.0), (0.0, 0.0, -50.0)):
        Home(*args)
    home = Home(1.0, 2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        home.lat0_deg = 3.0  # type: ignore[misc]


# --- ECEF <-> geodetic --------------------------------------------------------------------

def test_ecef_geodetic_round_trip_below_1e_9_deg():
    rng = random.Random(7)
    worst_deg, worst_h = 0.0, 0.0
    cases = [(lat, lon, h) for lat in (-90.0, -89.9999, 0.0, 45.0, 89.9, 90.0)
             for lon in (-180.0, 0.0, 179.999) for h in (-1000.0, 0.0, 1.0e5)]
    cases += [(rng.uniform(-90, 90), rng.uniform(-180, 180), rng.uniform(-1.0e4, 1.0e5)) for _ in range(3000)]
    for lat, lon, h in cases:
        lat2, lon2, h2 = geodetic_from_ecef(*ecef_from_geodetic(lat, lon, h))
        worst_deg = max(worst_deg, abs(lat2 - lat))
        if abs(lat) < 89.99:  # longitude is undefined at the poles
            worst_deg = max(worst_deg, abs((lon2 - lon + 180.0) % 360.0 - 180.0))
        worst_h = max(worst_h, abs(h2 - h))
    assert worst_deg < 1e-9
    assert worst_h < 1e-6


def test_ecef_known_points():
    assert ecef_from_geodetic(0.0, 0.0, 0.0) == pytest.approx((A_M, 0.0, 0.0), abs=1e-9)
    x, y, z = ecef_from_geodetic(90.0, 0.0, 0.0)
    assert math.hypot(x, y) < 1e-9 and z == pytest.approx(A_M * (1.0 - F), abs=1e-6)
    assert geodetic_from_ecef(0.0, 0.0, 6356752.314245179) == pytest.approx((90.0, 0.0, 0.0), abs=1e-9)


# --- NED round trips ----------------------------------------------------------------------

@pytest.mark.parametrize("home", HOMES, ids=lambda h: f"lat{h.lat0_deg}")
def test_ned_round_trip_10km_below_1e_6_m(home):
    rng = random.Random(int(home.lat0_deg * 1000))
    worst = 0.0
    for _ in range(500):
        r = 1.0e4 * math.sqrt(rng.random())
        b = rng.uniform(-math.pi, math.pi)
        n, e, d = r * math.cos(b), r * math.sin(b), rng.uniform(-100.0, 100.0)
        n2, e2, d2 = ned_from_geodetic(*geodetic_from_ned(n, e, d, home), home)
        worst = max(worst, math.dist((n, e, d), (n2, e2, d2)))
    assert worst < 1e-6


def test_home_maps_to_origin_and_across_the_antimeridian():
    home = Home(-16.5, 179.99, 0.0)
    assert ned_from_geodetic(home.lat0_deg, home.lon0_deg, home.h0_m, home) == pytest.approx((0, 0, 0), abs=1e-9)
    lat, lon, h = geodetic_from_ned(0.0, 5000.0, 0.0, home)
    assert lon < -179.9  # wrapped into (-180, 180]
    assert ned_from_geodetic(lat, lon, h, home) == pytest.approx((0.0, 5000.0, 0.0), abs=1e-6)
    assert ned_from_geodetic(lat, lon + 360.0, h, home) == pytest.approx((0.0, 5000.0, 0.0), abs=1e-6)


# --- independent distances ----------------------------------------------------------------

@pytest.mark.parametrize("lat0", LATITUDES_DEG)
def test_1km_north_and_east_are_1000m_by_vincenty(lat0):
    home = Home(lat0, 10.0, 0.0)
    for (n, e), az_expected in (((1000.0, 0.0), 0.0), ((0.0, 1000.0), math.pi / 2)):
        lat, lon, h = geodetic_from_ned(n, e, 0.0, home)
        s_m, az = vincenty_inverse(home.lat0_deg, home.lon0_deg, lat, lon)
        assert s_m == pytest.approx(1000.0, abs=1e-3)
        assert az == pytest.approx(az_expected, abs=1e-6)
        assert h == pytest.approx(1000.0**2 / (2 * 6.37e6), rel=0.01)  # tangent plane rises s^2/2R


@pytest.mark.parametrize("lat0", LATITUDES_DEG)
def test_geodesic_1000m_maps_to_1000m_in_ned(lat0):
    home = Home(lat0, 10.0, 0.0)
    # north: the latitude whose meridian arc from home is 1000 m
    lat_n = _bisect(lambda lat: meridian_arc_m(lat0, lat) - 1000.0, lat0, lat0 + 0.02)
    n, e, _ = ned_from_geodetic(lat_n, home.lon0_deg, 0.0, home)
    assert n == pytest.approx(1000.0, abs=1e-3) and e == pytest.approx(0.0, abs=1e-9)
    # east: the point on the home parallel at Vincenty distance 1000 m
    dlon = _bisect(lambda dl: vincenty_inverse(lat0, 10.0, lat0, 10.0 + dl)[0] - 1000.0, 0.0, 10.0)
    n, e, _ = ned_from_geodetic(lat0, 10.0 + dlon, 0.0, home)
    assert math.hypot(n, e) == pytest.approx(1000.0, abs=1e-3)


@pytest.mark.parametrize("lat0, published_m", [(0.0, 110574.0), (45.0, 111132.0)])
def test_length_of_a_degree_of_latitude(lat0, published_m):
    """Published WGS-84 length of 1 deg of latitude (110.574 km at 0 deg, 111.132 km at 45 deg)."""
    home = Home(lat0, 0.0, 0.0)
    d = 0.0005
    n_plus = ned_from_geodetic(lat0 + d, 0.0, 0.0, home)[0]
    n_minus = ned_from_geodetic(lat0 - d, 0.0, 0.0, home)[0]
    per_degree_m = (n_plus - n_minus) / (2 * d)
    assert per_degree_m == pytest.approx(published_m, abs=1.0)
    assert per_degree_m == pytest.approx(meridian_radius_m(lat0) * math.pi / 180.0, abs=1e-3)


# --- quantisation of GLOBAL_POSITION_INT ----------------------------------------------------

@pytest.mark.parametrize("home", HOMES, ids=lambda h: f"lat{h.lat0_deg}")
def test_1e7_degree_quantisation_below_1_2_cm_in_1km_mission(home):
    rng = random.Random(11)
    pts = [(n, e) for n in range(-1000, 1001, 50) for e in range(-1000, 1001, 50) if n * n + e * e <= 1.0e6]
    pts += [(rng.uniform(-707.0, 707.0), rng.uniform(-707.0, 707.0)) for _ in range(1000)]
    worst = 0.0
    for n, e in pts:
        lat, lon, h = geodetic_from_ned(n, e, 0.0, home)
        lat_q, lon_q, h_q = round(lat * 1e7) * 1e-7, round(lon * 1e7) * 1e-7, round(h * 1e3) * 1e-3
        n2, e2, d2 = ned_from_geodetic(lat_q, lon_q, h_q, home)
        worst = max(worst, math.dist((n, e, 0.0), (n2, e2, d2)))
    assert worst < 0.012
    # the bound is the half-step of 1e-7 deg in both axes: sqrt(2) * 5.6 mm at the equator
    assert worst < math.hypot(0.5e-7 * math.radians(1.0) * 6.4e6, 0.5e-7 * math.radians(1.0) * 6.4e6) + 1e-3
