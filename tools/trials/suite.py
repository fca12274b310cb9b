"""All the trials of one vessel: what ``usv trials`` runs, as numbers (``trials.json``).

``resolve(name)`` finds the vessel and its water: a scenario (its vessel, environment, time
step and start heading) or a vessel (calm water, ``DEFAULT_DT_S``). ``run_trials`` runs the
manoeuvres of ``tools.trials.manoeuvres`` on fresh boats from a factory and judges them by
``tools.trials.imo``. Keys of the result: docs/trials.md.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, Callable, Optional

from core.scenario import load_scenario
from core.scenario.file import SCENARIO_DIR, shipped_scenarios
from core.vessel import VESSEL_DIR, VesselModel, load_vessel, shipped_vessels
from sitl.dynamics import Hull
from sitl.environment import Calm, Environment
from sitl.setup import sitl_setup

from . import imo
from .manoeuvres import (
    DELTA_PER_RUDDER_DEG,
    BoatFactory,
    command_for_speed,
    reverse_spiral,
    stopping,
    test_speed_command,
    turning_circle,
    zigzag,
)
from .plant import PlantBoat, TrialError, twin_thrusters

DEFAULT_DT_S = 0.02
RUDDER_EQUIVALENT = (
    "delta = (T_port - T_stbd) / (T_port + T_stbd), the outer thruster at the approach thrust and "
    "the inner eased; full differential |delta| = 1 (inner propeller stopped) is the IMO 35 deg, "
    "a rudder angle of A deg is delta = A / 35"
)


@dataclass(frozen=True)
class Water:
    """What the trials run on: a vessel, its environment (a factory: a fresh one per
    manoeuvre), the plant's time step and the start heading."""

    vessel: VesselModel
    source: str
    make_environment: Callable[[], Environment]
    environment: str
    dt_s: float
    substeps: int = 1
    heading_rad: float = 0.0

    def boats(self) -> BoatFactory:
        return lambda: PlantBoat(
            self.vessel,
            self.dt_s,
            self.make_environment(),
            self.substeps,
            (0.0, 0.0, self.heading_rad, 0.0, 0.0, 0.0),
        )


def _is_vessel_file(path: Path) -> bool:
    try:
        return "mass" in tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def resolve(name: str, dt_s: Optional[float] = None) -> Water:
    """A shipped scenario or vessel name, or a ``.toml`` path of either."""
    path = Path(name)
    scenario = (path.suffix == ".toml" and path.is_file() and not _is_vessel_file(path)) or (
        path.suffix != ".toml" and (SCENARIO_DIR / f"{name}.toml").is_file()
    )
    vessel = (path.suffix == ".toml" and path.is_file() and _is_vessel_file(path)) or (
        path.suffix != ".toml" and (VESSEL_DIR / f"{name}.toml").is_file()
    )
    if scenario:
        setup = sitl_setup(load_scenario(name).sitl_view())
        view = setup.view
        if view.vessel is None:
            raise TrialError(f"scenario {name}: no vessel")
        return Water(
            view.vessel,
            f"scenario {view.name}",
            setup.make_environment,
            "the scenario's environment",
            view.dt_s if dt_s is None else dt_s,
            view.substeps,
            setup.initial_state[2],
        )
    if vessel:
        return Water(
            load_vessel(name),
            f"vessel {load_vessel(name).name}",
            Calm,
            "calm water",
            DEFAULT_DT_S if dt_s is None else dt_s,
        )
    if path.suffix == ".toml":
        raise TrialError(f"cannot read {name}: no such file")
    raise TrialError(
        f"unknown vessel or scenario {name!r} (vessels: {', '.join(shipped_vessels())}; "
        f"scenarios: {', '.join(shipped_scenarios())}; or give a .toml path)"
    )


def surge_drag(vessel: VesselModel) -> Callable[[float], float]:
    """The hull's calm-water resistance [N] in steady straight motion at ``u`` [m/s]."""
    hull = Hull(vessel, Calm())
    return lambda u: -hull.loads(0.0, (0.0, 0.0, 0.0, u, 0.0, 0.0), (0.0, 0.0, 0.0))[4]


def _plain(obj: Any) -> dict:
    """A manoeuvre's figures without its trace."""
    return {f.name: getattr(obj, f.name) for f in fields(obj) if f.name not in ("trace", "points")}


@dataclass
class Trials:
    """Every figure of one ``usv trials`` (``as_dict``: ``trials.json``) and the traces."""

    header: dict
    turning: (
        list  # manoeuvres.TurningCircle, [starboard full, port full, starboard half, port half]
    )
    pull_outs: list
    zigzags: list
    spiral: Any
    stop: Any
    criteria: list

    def as_dict(self) -> dict:
        sp = self.spiral
        return {
            **self.header,
            "turning_circles": [_plain(t) for t in self.turning],
            "pull_outs": [_plain(p) for p in self.pull_outs],
            "zigzags": [_plain(z) for z in self.zigzags],
            "reverse_spiral": {
                "points": [asdict(p) for p in sp.points],
                "hysteresis_width": sp.hysteresis_width,
            },
            "stopping": _plain(self.stop),
            "imo": [c.as_dict() for c in self.criteria],
            "imo_passed": all(c.passed for c in self.criteria),
        }

    def manoeuvres(self) -> list[tuple[str, str, Any]]:
        """``(key, title, trace)`` of every manoeuvre, in run order (figures, recording)."""
        out = []
        for t, p in zip(self.turning, self.pull_outs):
            size = "full" if abs(t.differential) == abs(self.turning[0].differential) else "half"
            out.append(
                (
                    f"turning_{t.side}_{size}",
                    f"turning circle to {t.side}, delta = {t.differential:+.2f}",
                    t.trace,
                )
            )
            out.append(
                (
                    f"pull_out_{p.side}_{size}",
                    f"pull-out after the {t.side} turn (delta {t.differential:+.2f} -> 0)",
                    p.trace,
                )
            )
        for z in self.zigzags:
            out.append(
                (
                    f"zigzag_{z.angle_deg:g}",
                    f"{z.angle_deg:g}/{z.angle_deg:g} zig-zag, delta = +-{z.differential:.3f}",
                    z.trace,
                )
            )
        out.append(("reverse_spiral", "reverse spiral", self.spiral.trace))
        out.append(("stopping", "stopping: full astern from the approach", self.stop.trace))
        return out


def run_trials(
    make_boat: BoatFactory,
    vessel: VesselModel,
    n_approach_radps: float,
    differential: float = 1.0,
    header: Optional[dict] = None,
    progress: Callable[[str], None] | None = None,
) -> Trials:
    """The trials of ``vessel`` on boats from ``make_boat`` at the approach propeller speed
    ``n_approach_radps``; turning circles at ``+-differential`` and half of it."""
    if not (math.isfinite(differential) and -1.0 <= differential <= 1.0) or differential == 0.0:
        raise TrialError(f"the differential must be in [-1, 1] and not 0, got {differential!r}")
    say = progress or (lambda _: None)
    full = abs(differential)
    turning, pulls = [], []
    for delta in (full, -full, 0.5 * full, -0.5 * full):
        say(f"turning circle, delta {delta:+.2f}")
        tc, po = turning_circle(make_boat, n_approach_radps, delta)
        turning.append(tc)
        pulls.append(po)
    zz = []
    for angle in (10.0, 20.0):
        say(f"{angle:g}/{angle:g} zig-zag")
        zz.append(zigzag(make_boat, n_approach_radps, angle))
    rates = [
        abs(t.steady_yaw_rate_degps) for t in turning[:2] if t.steady_yaw_rate_degps is not None
    ]
    say("reverse spiral")
    spiral = reverse_spiral(make_boat, n_approach_radps, min(rates) if rates else 10.0)
    say("stopping")
    stop = stopping(make_boat, n_approach_radps)
    speed = turning[0].approach_speed_mps
    crit = []
    if vessel.length_m > 0.0:
        crit = imo.criteria(
            vessel.length_m,
            speed,
            {t.side: t.advance_m for t in turning[:2]},
            {t.side: t.tactical_diameter_m for t in turning[:2]},
            zz[0].initial_turning_distance_m,
            (zz[0].first_overshoot_deg, zz[0].second_overshoot_deg),
            zz[1].first_overshoot_deg,
            stop.track_reach_m,
        )
    head = {
        "vessel": vessel.name,
        "length_m": vessel.length_m or None,
        "rudder_equivalent": RUDDER_EQUIVALENT,
        "delta_per_rudder_deg": DELTA_PER_RUDDER_DEG,
        "full_differential": full,
        "approach": {"propeller_speed_radps": n_approach_radps, "speed_mps": speed},
    }
    head.update(header or {})
    return Trials(head, turning, pulls, zz, spiral, stop, crit)


def approach_command(water: Water, speed_mps: Optional[float] = None) -> tuple[float, str]:
    """The approach's propeller speed (both) and how it was chosen: the IMO test power (85 %
    of the maximum) or the calm-water thrust for ``speed_mps``."""
    port, stbd = twin_thrusters(water.vessel)
    if speed_mps is None:
        return test_speed_command(
            port, stbd
        ), "85 % of the maximum propeller power (n = 0.85^(1/3) n_max)"
    return (
        command_for_speed(port, stbd, surge_drag(water.vessel), speed_mps),
        f"the calm-water thrust for {speed_mps:g} m/s",
    )


def trials_of(
    water: Water,
    speed_mps: Optional[float] = None,
    differential: float = 1.0,
    progress: Callable[[str], None] | None = None,
) -> Trials:
    """``usv trials``: the trials on the project's plant core in ``water`` (approach:
    :func:`approach_command`)."""
    n_a, approach = approach_command(water, speed_mps)
    header = {
        "source": water.source,
        "environment": water.environment,
        "dt_s": water.dt_s,
        "substeps": water.substeps,
    }
    tr = run_trials(water.boats(), water.vessel, n_a, differential, header, progress)
    tr.header["approach"]["definition"] = approach
    return tr
