"""Plausible twin-thruster hulls nobody tuned for (issue 18 item 3): a seeded family.

Hull ``index`` of family ``seed`` is drawn from its own random stream: a shipped base hull
(the Otter, L = 2.0 m, or the full CyberShip II, L = 1.255 m), a length ``L`` log-uniform in
``[1, 20]`` m, every coefficient Froude-scaled from the base (scale ``s = L / L0``: lengths
``s``, speeds ``s^0.5``, times ``s^0.5``, masses ``s^3``, forces ``s^3``, moments ``s^4``)

    m11, m22 ~ s^3     m33 ~ s^5     m23 = m32 ~ s^4
    d11, d22 ~ s^2.5   d33 ~ s^4.5   d23, d32 ~ s^3.5      (linear damping)
    d11q, d22q ~ s^2   d33q ~ s^5                          (quadratic damping)
    d22_r, d23_v, d32_v ~ s^3   d23_r, d32_r, d33_v ~ s^4   (cross quadratic damping)
    cross-flow strip length, draft, hull length and beam ~ s (its C_d dimensionless)
    eq (51) q ~ s^-0.5, k ~ s^-1
    thrust k n|n| with n ~ s^-0.5: k ~ s^4, n ~ s^-0.5; x, y, D ~ s; T_n ~ s^0.5

then each coefficient times its own factor uniform in ``[0.7, 1.3]`` (the inertia couplings
one factor, so ``m23 = m32``; the inertia block kept positive definite), each thruster's
lateral offset independently ``[0.7, 1.3]`` (an asymmetric layout), each propeller's forward
coefficient ``[0.9, 1.1]`` and its reverse-to-forward ratio ``[0.4, 0.9]`` (asymmetric thrust
curves). The box of eq (2) is what the thrusters realise; the battery scales with the
energy (``s^3``); ``r_max_radps`` is the hull's measured steady turn at full differential
thrust (``tools.flight.steady_turn_radps``'s open-loop run).
Cruise speed: 0.6 of the top speed at full forward thrust.

``scenario_data(data)`` expands a scenario's ``[hull_family]`` table (``seed``, ``index``,
``radius_lengths``): the hull, a circle of ``radius_lengths`` hull lengths at cruise speed,
current and wind Froude-scaled from the Otter's 0.2 m/s and 6 m/s (windage areas ``s^2``),
``los_pid``'s limits by its rule (lookahead four lengths, top speed), times in laps.
``usv sweep tools/campaign/hull_family.toml --set hull_family.index=0..19 --controller
asmc_extended,los_pid`` (the sweep expands the table per case, ``tools.campaign.cases``);
``python -m tools.hull_family SEED INDEX DIR`` writes a hull's vessel and scenario files for
``usv run`` (the two processes read files).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import zlib
from typing import Any

import numpy as np

from tools.flight import steady_turn_radps

#: the base hulls and their lengths [m]
BASES = (("otter", 2.0), ("cybership2", 1.255))
LENGTH_RANGE_M = (1.0, 20.0)
VARIATION = 0.3
CRUISE_FRACTION = 0.6

#: (field, Froude exponent) of the scaled coefficients; m23/m32 share one factor
_SCALED = (("m11", 3.0), ("m22", 3.0), ("m33", 5.0), ("d11", 2.5), ("d22", 2.5), ("d33", 4.5),
           ("d23", 3.5), ("d32", 3.5), ("d11_quad", 2.0), ("d22_quad", 2.0), ("d33_quad", 5.0))
#: the same for the terms a base may not have (a factor drawn only where the base has the term)
_SCALED_LATE = (("d22_r", 3.0), ("d23_v", 3.0), ("d23_r", 4.0), ("d32_v", 3.0), ("d32_r", 4.0), ("d33_v", 4.0),
                ("crossflow_cd", 0.0))


@dataclasses.dataclass(frozen=True)
class Hull:
    vessel: Any               # core.vessel.VesselModel
    base: str
    length_m: float
    cruise_mps: float
    top_speed_mps: float


def _rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(index), zlib.crc32(b"hull_family")])


def top_speed(vessel) -> float:
    """The steady speed at full forward thrust on the surge drag (linear, quadratic, eq 51)."""
    f = sum(sp.thrust_max_N for sp in vessel.thrusters)
    d, q = vessel.d11, vessel.d11_quad + vessel.quadratic[0] * vessel.d11
    k = vessel.cubic[0] * vessel.d11
    lo, hi = 0.0, 1.0
    while d * hi + q * hi * hi + k * hi ** 3 < f:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if d * mid + q * mid * mid + k * mid ** 3 < f else (lo, mid)
    return 0.5 * (lo + hi)


def _turn_time_s(vessel) -> float:
    """Long enough for the open-loop turn to settle: 30 yaw time constants ``m33 / d33``
    (at least 60 s, at most 600 s)."""
    return min(600.0, max(60.0, 30.0 * vessel.m33 / max(vessel.d33, 1e-9)))


@functools.lru_cache(maxsize=256)
def generate(seed: int, index: int) -> Hull:
    """Hull ``index`` of family ``seed`` (module doc)."""
    from core.thrusters import generalised_forces
    from core.vessel import load_vessel

    rng = _rng(seed, index)
    base_name, l0 = BASES[int(rng.integers(0, len(BASES)))]
    base = load_vessel(base_name)
    length = float(math.exp(rng.uniform(math.log(LENGTH_RANGE_M[0]), math.log(LENGTH_RANGE_M[1]))))
    s = length / l0
    vary = lambda: float(rng.uniform(1.0 - VARIATION, 1.0 + VARIATION))  # noqa: E731
    ch: dict[str, Any] = {}
    for name, p in _SCALED:
        ch[name] = getattr(base, name) * s ** p * vary()
    c = vary()
    ch["m23"], ch["m32"] = base.m23 * s ** 4 * c, base.m32 * s ** 4 * c
    while ch["m22"] * ch["m33"] <= 1.05 * ch["m23"] * ch["m32"]:      # keep the block positive definite
        ch["m23"] *= 0.5
        ch["m32"] *= 0.5
    ch["quadratic"] = tuple(q * s ** -0.5 for q in base.quadratic)
    ch.update(length_m=base.length_m * s, beam_m=base.beam_m * s, crossflow_length_m=base.crossflow_length_m * s,
              crossflow_draft_m=base.crossflow_draft_m * s)
    ch["cubic"] = tuple(k * s ** -1.0 for k in base.cubic)
    specs = []
    for sp in base.thrusters:
        k_pos = sp.k_pos * s ** 4 * float(rng.uniform(0.9, 1.1))
        ratio = float(rng.uniform(0.4, 0.9))
        n_max, n_min = sp.n_max_radps * s ** -0.5, sp.n_min_radps * s ** -0.5
        specs.append(dataclasses.replace(
            sp, x_m=sp.x_m * s, y_m=sp.y_m * s * vary(), k_pos=k_pos, k_neg=ratio * k_pos * (n_max / n_min) ** 2,
            n_max_radps=n_max, n_min_radps=n_min, time_constant_s=sp.time_constant_s * s ** 0.5,
            propeller_diameter_m=sp.propeller_diameter_m * s))
    specs = tuple(specs)
    fwd = sum(sp.thrust_max_N for sp in specs)
    rev = sum(sp.thrust_min_N for sp in specs)
    yaw = min(abs(generalised_forces([sp.thrust_max_N if sp.y_m < 0 else sp.thrust_min_N for sp in specs], specs)[1]),
              abs(generalised_forces([sp.thrust_min_N if sp.y_m < 0 else sp.thrust_max_N for sp in specs], specs)[1]))
    ch["tau_u_N"] = (rev, fwd)
    ch["tau_r_Nm"] = (-yaw, yaw)
    ch["thrusters"] = specs
    if base.battery is not None:
        b = base.battery
        ch["battery"] = dataclasses.replace(b, capacity_Ah=b.capacity_Ah * s ** 3, hotel_power_W=b.hotel_power_W * s ** 3.5,
                                            internal_resistance_ohm=b.internal_resistance_ohm * s ** -3.0)
    # drawn last, so that the draws above are those of a base without these terms
    for name, p in _SCALED_LATE:
        ch[name] = getattr(base, name) * s ** p * vary() if getattr(base, name) else 0.0
    name = f"hull_{int(seed)}_{int(index):03d}"
    vessel = dataclasses.replace(base, name=name, description=f"generated from {base_name}, L = {length:.2f} m",
                                 r_max_radps=math.inf, **ch)
    vessel = dataclasses.replace(vessel, r_max_radps=steady_turn_radps(vessel, t_s=_turn_time_s(vessel), dt_s=0.05))
    u_top = top_speed(vessel)
    return Hull(vessel, base_name, length, CRUISE_FRACTION * u_top, u_top)


def scenario_data(data: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """A scenario's data with its ``[hull_family]`` expanded (module doc): the new data (the
    ``[hull_family]`` and ``[vessel]`` tables replaced) and the hull's vessel."""
    fam = data["hull_family"]
    known = {"seed", "index", "radius_lengths"}
    if not isinstance(fam, dict) or set(fam) - known or not {"seed", "index"} <= set(fam):
        raise ValueError(f"[hull_family] needs seed and index (and radius_lengths); known: {', '.join(sorted(known))}")
    for key in ("seed", "index"):
        if not isinstance(fam[key], int) or isinstance(fam[key], bool) or fam[key] < 0:
            raise ValueError(f"[hull_family].{key} must be an integer >= 0, got {fam[key]!r}")
    radius_l = fam.get("radius_lengths", 15.0)
    if not (isinstance(radius_l, (int, float)) and 10.0 <= radius_l <= 20.0):
        raise ValueError(f"[hull_family].radius_lengths must be in [10, 20], got {radius_l!r}")
    hull = generate(fam["seed"], fam["index"])
    s = hull.length_m / 2.0                      # Froude scale from the Otter's environment
    out = copy.deepcopy({k: v for k, v in data.items() if k not in ("hull_family", "vessel")})
    u, radius = hull.cruise_mps, float(radius_l) * hull.length_m
    lap = 2.0 * math.pi * radius / u
    out["t_final_s"] = 2.5 * lap
    out["steady_after_s"] = 1.0 * lap
    traj = out.setdefault("trajectory", {})
    traj.update(type="circle", radius_m=radius, speed_mps=u, clockwise=True, centre_x_m=0.0, centre_y_m=radius,
                phase_rad=-math.pi / 2)
    env = out.setdefault("environment", {})
    env.setdefault("current", {}).update(mean_speed_mps=0.2 * math.sqrt(s), speed_max_mps=0.4 * math.sqrt(s))
    wind = env.setdefault("wind", {})
    wind.update(speed_mps=6.0 * math.sqrt(s), A_Fw_m2=0.3 * s * s, A_Lw_m2=0.8 * s * s, L_m=hull.length_m)
    if "gust_sigma_mps" in wind:
        wind["gust_sigma_mps"] = float(wind["gust_sigma_mps"]) * math.sqrt(s)
    ini = out.setdefault("initial_state", {})
    ini.update(x_m=-0.1 * hull.length_m, y_m=-0.1 * hull.length_m)
    ctrl = out.setdefault("controller", {})
    lp = ctrl.setdefault("los_pid", {})
    lp.update(lookahead_min_m=4.0 * hull.length_m, speed_max_mps=0.97 * hull.top_speed_mps,
              rate_ff_coupling=hull.vessel.yaw_coupling != "none")
    out["description"] = (f"{hull.vessel.name}: {hull.vessel.description}, circle {radius:.1f} m at "
                          f"{u:.2f} m/s, current and wind Froude-scaled")
    return out, hull.vessel


def vessel_toml(vessel) -> str:
    """A vessel file of ``vessel`` (``core.vessel.load_vessel`` reads it back)."""
    def num(x: float) -> str:
        return repr(float(x))

    def arr(xs) -> str:
        return "[" + ", ".join(num(x) for x in xs) + "]"

    v = vessel
    lines = [f'name = "{v.name}"', f'description = "{v.description}"', "", "[mass]",
             f"m11 = {num(v.m11)}", f"m22 = {num(v.m22)}", f"m33 = {num(v.m33)}", f"m23 = {num(v.m23)}",
             f"m32 = {num(v.m32)}", "", "[damping]", f"d11 = {num(v.d11)}", f"d22 = {num(v.d22)}",
             f"d33 = {num(v.d33)}", f"d23 = {num(v.d23)}", f"d32 = {num(v.d32)}", "", "[damping_quadratic]",
             f"d11 = {num(v.d11_quad)}", f"d22 = {num(v.d22_quad)}", f"d33 = {num(v.d33_quad)}",
             *(f"{k} = {num(getattr(v, k))}" for k, _ in _SCALED_LATE[:6]), "",
             "[hull]", f"length_m = {num(v.length_m)}", f"beam_m = {num(v.beam_m)}", "",
             *([] if not v.crossflow_length_m else
               ["[crossflow]", f"length_m = {num(v.crossflow_length_m)}", f"draft_m = {num(v.crossflow_draft_m)}",
                f"drag_coefficient = {num(v.crossflow_cd)}", f"density_kgpm3 = {num(v.water_density_kgpm3)}", ""]),
             "[coupling]", f'yaw = "{v.yaw_coupling}"', "", "[unmodeled]", f"quadratic = {arr(v.quadratic)}",
             f"cubic = {arr(v.cubic)}", "", "[limits]", f"tau_u_N = {arr(v.tau_u_N)}", f"tau_r_Nm = {arr(v.tau_r_Nm)}",
             f"r_max_radps = {num(v.r_max_radps)}"]
    for sp in v.thrusters:
        lines += ["", "[[thrusters]]"]
        for f in dataclasses.fields(sp):
            val = getattr(sp, f.name)
            lines.append(f'{f.name} = "{val}"' if isinstance(val, str) else f"{f.name} = {num(val)}")
    if v.battery is not None:
        lines += ["", "[battery]"]
        for f in dataclasses.fields(v.battery):
            val = getattr(v.battery, f.name)
            if isinstance(val, (tuple, list)):
                if val:
                    lines.append(f"{f.name} = {arr(val)}")
            elif isinstance(val, bool) or isinstance(val, int):
                lines.append(f"{f.name} = {val}")
            elif val is not None:
                lines.append(f"{f.name} = {num(val)}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys
    import tomllib
    from pathlib import Path

    p = argparse.ArgumentParser(prog="python -m tools.hull_family",
                                description="write hull INDEX of family SEED: its vessel file and its circle scenario")
    p.add_argument("seed", type=int)
    p.add_argument("index", type=int)
    p.add_argument("out", type=Path)
    p.add_argument("--base", type=Path, default=Path(__file__).parent / "campaign" / "hull_family.toml",
                   help="the family's base scenario (tools/campaign/hull_family.toml)")
    p.add_argument("--radius-lengths", type=float, default=15.0)
    args = p.parse_args(argv)
    if args.seed < 0 or args.index < 0:
        print("python -m tools.hull_family: seed and index must be >= 0", file=sys.stderr)
        return 2
    data = tomllib.loads(args.base.read_text())
    data["hull_family"] = {"seed": args.seed, "index": args.index, "radius_lengths": args.radius_lengths}
    try:
        scen, vessel = scenario_data(data)
    except ValueError as exc:
        print(f"python -m tools.hull_family: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{vessel.name}.toml").write_text(vessel_toml(vessel))
    scen["name"] = f"{vessel.name}_circle"
    scen["vessel"] = {"model": f"{vessel.name}.toml"}
    (args.out / f"{vessel.name}_circle.toml").write_text(_scenario_toml(scen))
    print(args.out / f"{vessel.name}_circle.toml")
    return 0


def _scenario_toml(data: dict) -> str:
    """A scenario dict as TOML (scalars, arrays of numbers, nested tables)."""
    def val(x) -> str:
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, str):
            return '"' + x.replace('"', "'") + '"'
        if isinstance(x, (list, tuple)):
            return "[" + ", ".join(val(e) for e in x) + "]"
        if isinstance(x, dict):
            return "{ " + ", ".join(f"{k} = {val(v)}" for k, v in x.items()) + " }"
        return repr(float(x)) if isinstance(x, float) else str(x)

    lines, tables = [], []

    def table(prefix: str, d: dict) -> None:
        scal = {k: v for k, v in d.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in d.items() if isinstance(v, dict)}
        if prefix:
            tables.append(f"\n[{prefix}]")
            tables.extend(f"{k} = {val(v)}" for k, v in scal.items())
        else:
            lines.extend(f"{k} = {val(v)}" for k, v in scal.items())
        for k, v in subs.items():
            table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    return "\n".join(lines + tables) + "\n"


if __name__ == "__main__":
    import sys

    sys.exit(main())
