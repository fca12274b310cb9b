"""Exact WGS-84 conversions: geodetic <-> ECEF <-> local NED tangent plane at a home.

The autopilot works in a flat local NED frame (x north, y east, z down) whose origin is
the home point; MAVLink carries WGS-84 latitude / longitude in 1e-7 degree integers. These
functions are the exact (not flat-earth) link between the two, with no dependency beyond
the standard library.

Ellipsoid (WGS-84, NIMA TR8350.2): semi-major axis ``a = 6378137 m``, flattening
``f = 1 / 298.257223563``, first eccentricity squared ``e2 = f (2 - f)``.

Formulas (angles in radians inside, degrees only at the function boundary):

* geodetic -> ECEF, the standard closed form (e.g. NIMA TR8350.2; Hofmann-Wellenhof et
  al., *GNSS*, 2008), with the prime vertical radius ``N = a / sqrt(1 - e2 sin^2 phi)``::

      X = (N + h) cos phi cos lam
      Y = (N + h) cos phi sin lam
      Z = (N (1 - e2) + h) sin phi

* ECEF -> geodetic: Bowring's method (B. R. Bowring, "Transformation from spatial to
  geographical coordinates", Survey Review 23(181), 323-327, 1976), iterated on the parametric
  (reduced) latitude ``beta`` until it no longer changes. With ``p = sqrt(X^2 + Y^2)``,
  ``b = a (1 - f)``, ``ep2 = e2 / (1 - e2)``::

      beta_0 = atan2(Z, (1 - f) p)
      phi    = atan2(Z + ep2 b sin^3 beta, p - e2 a cos^3 beta)
      beta   = atan2((1 - f) sin phi, cos phi)          (repeat)

  One step is already better than 1e-9 degree for terrestrial heights; the loop stops at
  machine precision (typically two or three steps, at most ``_MAX_ITER``). Height uses the
  form that is well conditioned at every latitude, poles included::

      h = p cos phi + Z sin phi - a sqrt(1 - e2 sin^2 phi)

  Longitude is ``atan2(Y, X)`` in (-180, 180].

* ECEF <-> NED at the home ``(phi0, lam0)``: the rotation ``R`` whose rows are the north,
  east and down unit vectors at home, applied to the ECEF difference from home (and its
  transpose back)::

      n = -sin phi0 cos lam0 dX - sin phi0 sin lam0 dY + cos phi0 dZ
      e = -sin lam0 dX          + cos lam0 dY
      d = -cos phi0 cos lam0 dX - cos phi0 sin lam0 dY - sin phi0 dZ

The NED frame is the tangent plane at home: a point at ``d = 0`` far from home lies above
the ellipsoid by about ``s^2 / (2 R)`` (7.8 cm at 1 km, 7.8 m at 10 km).
"""

from __future__ import annotations

from core.native import python_class

import functools
import math
from dataclasses import MISSING, dataclass

from core.fields import check_fields, spec

#: WGS-84 semi-major axis [m].
A_M = 6378137.0
#: WGS-84 flattening.
F = 1.0 / 298.257223563
#: First eccentricity squared.
E2 = F * (2.0 - F)
#: Semi-minor axis [m].
B_M = A_M * (1.0 - F)
#: Second eccentricity squared.
EP2 = E2 / (1.0 - E2)

_MAX_ITER = 10


@python_class
@dataclass(frozen=True, slots=True)
class Home:
    """The origin of the local NED frame: WGS-84 latitude, longitude [deg], height [m].

    ``h0_m`` must be in the same vertical datum as the altitudes later converted with it
    (ellipsoidal or MSL); a datum offset ``dh`` moves horizontal positions only by about
    ``dh * s / R`` (1.6 mm per 10 m at 1 km from home).
    """

    lat0_deg: float = spec(MISSING, "deg", "WGS-84 latitude of the origin", ge=-90.0, le=90.0)
    lon0_deg: float = spec(MISSING, "deg", "WGS-84 longitude of the origin", ge=-180.0, le=180.0)
    h0_m: float = spec(0.0, "m", "Height of the origin (the datum of the altitudes converted with it)")

    def __post_init__(self) -> None:
        check_fields(self, "home")


#: The home when a scenario gives none: Trondheim harbour.
DEFAULT_HOME = Home(63.4305, 10.3951, 0.0)


def ecef_from_geodetic(lat_deg: float, lon_deg: float, h_m: float) -> tuple[float, float, float]:
    """WGS-84 geodetic -> ECEF [m]: ``X = (N+h) cos phi cos lam``, ``Y = (N+h) cos phi sin lam``,
    ``Z = (N (1-e2) + h) sin phi``, ``N = a / sqrt(1 - e2 sin^2 phi)``."""
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and math.isfinite(h_m)):
        raise ValueError(f"geodetic coordinates must be finite, got {(lat_deg, lon_deg, h_m)}")
    if abs(lat_deg) > 90.0:
        raise ValueError(f"|lat_deg| must be <= 90, got {lat_deg}")
    phi = math.radians(lat_deg)
    lam = math.radians(lon_deg)
    s_phi, c_phi = math.sin(phi), math.cos(phi)
    n_m = A_M / math.sqrt(1.0 - E2 * s_phi * s_phi)
    return (
        (n_m + h_m) * c_phi * math.cos(lam),
        (n_m + h_m) * c_phi * math.sin(lam),
        (n_m * (1.0 - E2) + h_m) * s_phi,
    )


def geodetic_from_ecef(x_m: float, y_m: float, z_m: float) -> tuple[float, float, float]:
    """ECEF [m] -> WGS-84 ``(lat_deg, lon_deg, h_m)`` by Bowring's iteration (module doc).

    Accurate to machine precision (~1e-14 degree, ~1e-9 m) from the Earth's centre region
    outwards; at the exact centre the latitude is 0 and the height ``-a``.
    """
    if not (math.isfinite(x_m) and math.isfinite(y_m) and math.isfinite(z_m)):
        raise ValueError(f"ECEF coordinates must be finite, got {(x_m, y_m, z_m)}")
    p = math.hypot(x_m, y_m)
    lam = math.atan2(y_m, x_m)
    beta = math.atan2(z_m, (1.0 - F) * p)
    phi = 0.0
    for _ in range(_MAX_ITER):
        s_b, c_b = math.sin(beta), math.cos(beta)
        phi = math.atan2(z_m + EP2 * B_M * s_b * s_b * s_b, p - E2 * A_M * c_b * c_b * c_b)
        beta_new = math.atan2((1.0 - F) * math.sin(phi), math.cos(phi))
        if beta_new == beta:
            break
        beta = beta_new
    s_phi, c_phi = math.sin(phi), math.cos(phi)
    h_m = p * c_phi + z_m * s_phi - A_M * math.sqrt(1.0 - E2 * s_phi * s_phi)
    return math.degrees(phi), math.degrees(lam), h_m


@functools.lru_cache(maxsize=16)
def _frame(home: Home) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """Home's ECEF position and the sines/cosines of its latitude and longitude (a run has one
    home: computed once, not per message)."""
    phi0 = math.radians(home.lat0_deg)
    lam0 = math.radians(home.lon0_deg)
    return (ecef_from_geodetic(home.lat0_deg, home.lon0_deg, home.h0_m),
            (math.sin(phi0), math.cos(phi0), math.sin(lam0), math.cos(lam0)))


def ned_from_ecef(x_m: float, y_m: float, z_m: float, home: Home) -> tuple[float, float, float]:
    """ECEF [m] -> local NED ``(n_m, e_m, d_m)`` at ``home`` (rotation in the module doc)."""
    (x0, y0, z0), (sp, cp, sl, cl) = _frame(home)
    dx, dy, dz = x_m - x0, y_m - y0, z_m - z0
    t = cl * dx + sl * dy  # component along the home meridian plane's equatorial direction
    n_m = -sp * t + cp * dz
    e_m = -sl * dx + cl * dy
    d_m = -cp * t - sp * dz
    return n_m, e_m, d_m


def ecef_from_ned(n_m: float, e_m: float, d_m: float, home: Home) -> tuple[float, float, float]:
    """Local NED at ``home`` -> ECEF [m]: the transpose of the rotation of :func:`ned_from_ecef`."""
    if not (math.isfinite(n_m) and math.isfinite(e_m) and math.isfinite(d_m)):
        raise ValueError(f"NED coordinates must be finite, got {(n_m, e_m, d_m)}")
    (x0, y0, z0), (sp, cp, sl, cl) = _frame(home)
    t = -sp * n_m - cp * d_m
    return x0 + cl * t - sl * e_m, y0 + sl * t + cl * e_m, z0 + cp * n_m - sp * d_m


def ned_from_geodetic(lat_deg: float, lon_deg: float, h_m: float, home: Home) -> tuple[float, float, float]:
    """WGS-84 geodetic -> local NED ``(n_m, e_m, d_m)`` at ``home`` (exact, via ECEF)."""
    return ned_from_ecef(*ecef_from_geodetic(lat_deg, lon_deg, h_m), home)


def geodetic_from_ned(n_m: float, e_m: float, d_m: float, home: Home) -> tuple[float, float, float]:
    """Local NED at ``home`` -> WGS-84 ``(lat_deg, lon_deg, h_m)`` (exact, via ECEF)."""
    return geodetic_from_ecef(*ecef_from_ned(n_m, e_m, d_m, home))
