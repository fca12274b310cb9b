"""The project's recording schema: what a run's Rerun recording holds and where.

Shared by both processes (which write it) and ``usv review`` (which reads it back): the
application id and schema version every part's meta document carries, the timelines, the
entity paths (``PATHS``: map, controller signals, SITL truth, loop, events, meta), the
controller signals' paths (``SIGNAL_PATHS``, from ``core.interface.SIGNALS``), series names
and colours, and the map frame. ``recording_sink.RecordingSink`` writes it with the generic
``drivers.rerun_sink``; ``recording_blueprint`` lays it out. Layout and frame: ``docs/recordings.md``.

Map frame: Rerun's 2D view is y-down and ignores view coordinates (rerun issue #1387), so
map entities are logged at ``(east, -north)`` in metres: north is up on screen, east to
the right, as in ``tools/figures.py``. :func:`ned_to_map` / :func:`map_to_ned` convert.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from core.interface import SIGNALS
from drivers.rerun_sink import default_series_name

APPLICATION_ID = "usv"
SCHEMA = "usv-rerun"
SCHEMA_VERSION = 1
SIM_TIME = "sim_time"
WALL_TIME = "wall_time"
META_PREFIX = "/meta"
MAP_FRAME = "x = east [m], y = -north [m] (north up in the y-down 2D view)"


@dataclass(frozen=True)
class EntityPaths:
    """Every entity path of a recording, in one place (``PATHS``)."""

    # map (2D, metres, frame (east, -north))
    map: str = "/map"
    boat: str = "/map/boat"                  # Points2D, the vessel position
    hull: str = "/map/hull"                  # LineStrips2D, closed hull outline at the heading
    trail: str = "/map/trail"                # LineStrips2D, one segment per map tick (blueprint shows all history)
    reference: str = "/map/reference"        # LineStrips2D, the desired path (static)
    target: str = "/map/target"              # Points2D, the current reference point
    waypoints: str = "/map/waypoints"        # Points2D (static)
    current: str = "/map/current"            # Arrows2D at the boat, ocean current
    wind: str = "/map/wind"                  # Arrows2D at the boat, wind
    # controller signals
    x_e: str = "/errors/x_e"
    y_e: str = "/errors/y_e"
    u_e: str = "/velocity_errors/u_e"
    v_e: str = "/velocity_errors/v_e"
    s1: str = "/surfaces/s1"
    s2: str = "/surfaces/s2"
    tau_u_commanded: str = "/forces/tau_u/commanded"
    tau_u_applied: str = "/forces/tau_u/applied"
    tau_u_limit_max: str = "/forces/tau_u/limit_max"
    tau_u_limit_min: str = "/forces/tau_u/limit_min"
    tau_r_commanded: str = "/forces/tau_r/commanded"
    tau_r_applied: str = "/forces/tau_r/applied"
    tau_r_limit_max: str = "/forces/tau_r/limit_max"
    tau_r_limit_min: str = "/forces/tau_r/limit_min"
    zeta_u: str = "/auxiliary/zeta_u"
    zeta_r: str = "/auxiliary/zeta_r"
    beta_u: str = "/auxiliary/beta_u"
    beta_r: str = "/auxiliary/beta_r"
    du_hat: str = "/adaptive/du_hat"
    dr_hat: str = "/adaptive/dr_hat"
    theta1: str = "/adaptive/theta1"
    theta2: str = "/adaptive/theta2"
    nn_u: str = "/adaptive/nn_u"
    nn_r: str = "/adaptive/nn_r"
    alpha_u: str = "/alpha_u"
    alpha_v: str = "/alpha_v"
    # SITL truth
    true_d_u: str = "/disturbance/true/d_u"
    true_d_v: str = "/disturbance/true/d_v"
    true_d_r: str = "/disturbance/true/d_r"
    battery_voltage: str = "/battery/voltage"  # the simulated pack's terminal voltage [V]
    battery_current: str = "/battery/current"  # [A]
    battery_soc: str = "/battery/soc"          # state of charge [%]
    true_x: str = "/position/true/x"          # the boat's real position (NED north, east [m])
    true_y: str = "/position/true/y"
    # the autopilot's reference position at each control step (NED north, east [m])
    reference_x: str = "/position/reference/x"
    reference_y: str = "/position/reference/y"
    # loop and events
    loop_period: str = "/loop/period"
    loop_overruns: str = "/loop/overruns"
    nav_age: str = "/loop/nav_age"
    events: str = "/events"

    @staticmethod
    def thruster(i: int, what: str) -> str:
        """``/thrusters/<i>/<what>``: ``command`` (raw ESC command), ``rpm`` (ESC feedback),
        ``thrust`` (SITL, N)."""
        return f"/thrusters/{int(i)}/{what}"

    @staticmethod
    def stage(process: str, name: str) -> str:
        """``/loop/stages/<autopilot|sitl>/<stage>``: a stage's mean cost per step over the
        last simulated second [us] (``core.stage_times``)."""
        return f"/loop/stages/{process}/{name}"

    @staticmethod
    def trial(manoeuvre: str, what: str) -> str:
        """``/trials/<manoeuvre>/<what>`` (``usv trials``): ``track`` (map frame, static),
        ``heading_change_deg``, ``yaw_rate_degps``, ``differential``."""
        return f"/trials/{manoeuvre}/{what}"

    @staticmethod
    def force(axis: str, kind: str) -> str:
        """``/forces/<tau_u|tau_r>/<commanded|applied|limit_max|limit_min|...>``."""
        return f"/forces/{axis}/{kind}"

    @staticmethod
    def meta(process: str) -> str:
        return f"{META_PREFIX}/{process}"


PATHS = EntityPaths()

_NAMED_SIGNALS = {
    "tau_cu_N": PATHS.tau_u_commanded, "tau_cr_Nm": PATHS.tau_r_commanded,
    "tau_u_N": PATHS.tau_u_applied, "tau_r_Nm": PATHS.tau_r_applied,
    "x_e_m": PATHS.x_e, "y_e_m": PATHS.y_e, "u_e_mps": PATHS.u_e, "v_e_mps": PATHS.v_e,
    "s1": PATHS.s1, "s2": PATHS.s2, "alpha_u_mps": PATHS.alpha_u, "alpha_v_mps": PATHS.alpha_v,
    "du_hat_N": PATHS.du_hat, "dr_hat_Nm": PATHS.dr_hat, "theta1_hat": PATHS.theta1, "theta2_hat": PATHS.theta2,
    "nn_u_N": PATHS.nn_u, "nn_r": PATHS.nn_r, "zeta_u": PATHS.zeta_u, "zeta_r": PATHS.zeta_r,
    "beta_u": PATHS.beta_u, "beta_r": PATHS.beta_r,
}

#: ``ControlOutput`` field name (``core.interface.SIGNALS``) -> entity path (a signal without
#: a place of its own: ``/signals/<name>``).
SIGNAL_PATHS: dict[str, str] = {name: _NAMED_SIGNALS.get(name, f"/signals/{name}") for name in SIGNALS}

BLUE, ORANGE, GREEN, RED, PURPLE = (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189)
GREY, BLACK = (127, 127, 127), (30, 30, 30)

#: Display name and colour of the known series (others: a name from the path, a palette colour).
SERIES_STYLE = MappingProxyType({
    PATHS.x_e: ("x_e [m]", BLUE), PATHS.y_e: ("y_e [m]", ORANGE),
    PATHS.u_e: ("u_e [m/s]", BLUE), PATHS.v_e: ("v_e [m/s]", ORANGE),
    PATHS.s1: ("s1", BLUE), PATHS.s2: ("s2", ORANGE),
    PATHS.tau_u_commanded: ("tau_u commanded [N]", BLUE), PATHS.tau_u_applied: ("tau_u applied [N]", ORANGE),
    PATHS.tau_u_limit_max: ("tau_u max", GREY), PATHS.tau_u_limit_min: ("tau_u min", GREY),
    PATHS.tau_r_commanded: ("tau_r commanded [N m]", GREEN), PATHS.tau_r_applied: ("tau_r applied [N m]", RED),
    PATHS.tau_r_limit_max: ("tau_r max", GREY), PATHS.tau_r_limit_min: ("tau_r min", GREY),
    PATHS.du_hat: ("d_u hat [N]", BLUE), PATHS.dr_hat: ("d_r hat [N m]", GREEN),
    PATHS.true_d_u: ("d_u true [N]", BLACK), PATHS.true_d_v: ("d_v true [N]", GREY),
    PATHS.true_d_r: ("d_r true [N m]", PURPLE),
    PATHS.theta1: ("theta1 hat", ORANGE), PATHS.theta2: ("theta2 hat", RED),
    PATHS.battery_voltage: ("battery voltage [V]", BLUE), PATHS.battery_current: ("battery current [A]", RED),
    PATHS.battery_soc: ("state of charge [%]", GREEN),
    PATHS.loop_period: ("loop period [s]", BLUE), PATHS.loop_overruns: ("overruns", RED),
})


def series_name(path: str) -> str:
    """The legend name of a series without a style of its own (``/thrusters/0/rpm`` ->
    ``thruster 0 rpm``, ``/a/b/c`` -> ``b c``)."""
    parts = path.strip("/").split("/")
    if parts[0] == "thrusters" and len(parts) >= 3:
        return f"thruster {parts[1]} {' '.join(parts[2:])}"
    return default_series_name(path)


# -- map frame ------------------------------------------------------------------------------


def ned_to_map(ned) -> np.ndarray:
    """NED positions (..., 2) as (north, east) -> Rerun 2D map (east, -north): north up on
    the y-down canvas."""
    a = np.asarray(ned, dtype=float)
    return np.stack([a[..., 1], -a[..., 0]], axis=-1)


def map_to_ned(map_xy) -> np.ndarray:
    """Map positions (..., 2) -> NED (..., 2) as (north, east)."""
    a = np.asarray(map_xy, dtype=float)
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def hull_outline(length_m: float, beam_m: float) -> np.ndarray:
    """Closed body-frame outline (x forward, y starboard) of a pointed hull, (6, 2)."""
    L, B = 0.5 * length_m, 0.5 * beam_m
    return np.array([[L, 0.0], [0.4 * L, B], [-L, B], [-L, -B], [0.4 * L, -B], [L, 0.0]])
