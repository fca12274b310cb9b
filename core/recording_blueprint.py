"""The default layout of a run's recording in the Rerun viewer (sent with the autopilot's part).

Map and events on the left; errors, forces, estimates against the SITL's truth, thrusters
and the loop (and the SITL's battery) on the right; the ``sim_time`` timeline selected. Entities from
``core.recording``; ``rerun.blueprint`` is imported only when a blueprint is built.
"""

from __future__ import annotations

from .recording import PATHS, SIM_TIME


def default_blueprint(n_thrusters: int = 2):
    """Map and events on the left; errors, forces, estimates vs truth, thrusters and the
    loop on the right; the ``sim_time`` timeline selected."""
    import rerun.blueprint as rrb  # noqa: PLC0415

    history = rrb.VisibleTimeRanges(timeline=SIM_TIME, start=rrb.TimeRangeBoundary.infinite(),
                                    end=rrb.TimeRangeBoundary.cursor_relative())
    left = rrb.Vertical(
        rrb.Spatial2DView(name="map (north up, metres)", origin=PATHS.map, overrides={PATHS.trail: history}),
        rrb.TextLogView(name="events", origin=PATHS.events),
        row_shares=[4, 1],
    )
    thrusters = [rrb.TimeSeriesView(name="thruster commands", contents=[PATHS.thruster(i, "command") for i in range(n_thrusters)]),
                 rrb.TimeSeriesView(name="thruster rpm / thrust",
                                    contents=[PATHS.thruster(i, w) for i in range(n_thrusters) for w in ("rpm", "thrust")])]
    right = rrb.Vertical(
        rrb.TimeSeriesView(name="position errors", origin="/errors"),
        rrb.Tabs(rrb.TimeSeriesView(name="velocity errors", origin="/velocity_errors"),
                 rrb.TimeSeriesView(name="sliding surfaces", origin="/surfaces"),
                 rrb.TimeSeriesView(name="auxiliary / alpha", contents=["/auxiliary/**", "/alpha_u", "/alpha_v"])),
        rrb.Tabs(rrb.TimeSeriesView(name="tau_u", origin="/forces/tau_u"),
                 rrb.TimeSeriesView(name="tau_r", origin="/forces/tau_r")),
        rrb.Tabs(rrb.TimeSeriesView(name="d_u: estimate vs true", contents=[PATHS.du_hat, PATHS.true_d_u]),
                 rrb.TimeSeriesView(name="d_r: estimate vs true", contents=[PATHS.dr_hat, PATHS.true_d_r]),
                 rrb.TimeSeriesView(name="adaptive gains", contents=[PATHS.theta1, PATHS.theta2, PATHS.nn_u, PATHS.nn_r])),
        rrb.Tabs(*thrusters),
        rrb.Tabs(rrb.TimeSeriesView(name="loop", origin="/loop"),
                 rrb.TimeSeriesView(name="battery", origin="/battery")),
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[2, 3]), rrb.TimePanel(timeline=SIM_TIME))
