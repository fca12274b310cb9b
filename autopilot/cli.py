"""``python -m autopilot`` (also ``usv autopilot``): the autopilot process's command line.

Opens the links (navigation MAVLink, CAN bus, ground-station MAVLink, Rerun), picks the
clock and hands everything to ``autopilot.runner.AutopilotRunner``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path


from drivers.dronecan_codec import DECODED_DTIDS, message_filters
from drivers.mavlink_link import MavlinkLink, check_url, passphrase_key
from core.recording_sink import RecordingSink, config_from_args
from drivers.rerun_sink import add_rerun_arguments
from drivers.signals import StopFlag
from drivers.tlog import TlogWriter
from core.process_args import add_process_arguments, check_common, instance_of, mavlink_url, open_can

from .gcs.router import requires_signature

from .clock import LockstepClock, WallClock
from .navigation.intake import source_messages
from .runner import AutopilotRunner


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_process_arguments(p, True,
                          "MAVLink URL of the navigation source (udpin:/udpout:/tcp:/serial device)",
                          "run on the SITL's simulated time (default)", "run on the monotonic clock")
    p.add_argument("--controller", default=None, help="override the scenario's controller")
    p.add_argument("--ready-file", type=Path, default=None, help="touched once the links are open (for supervisors)")
    p.add_argument("--tf", type=float, default=None, help="length of the run, if not the scenario's t_final_s")
    p.add_argument("--mission", type=Path, default=None,
                   help="a mission to start with (QGC WPL 110 or QGroundControl .plan); AUTO follows it")
    p.add_argument("--params", type=Path, default=None,
                   help="parameter file (NAME VALUE lines, as MAVProxy's param save): loaded at start, saved on change")
    p.add_argument("--gcs", default=None,
                   help="MAVLink URL of the ground-station link (udpout:/udpin:/tcpin:), or 'none' (default: "
                        "udpout:127.0.0.1:14550, + 10 N with --instance N)")
    p.add_argument("--design-disturbance", type=float, nargs=2, default=None, metavar=("D_U_N", "D_R_NM"),
                   help="the disturbance bound the robust design (smc_baseline) assumes, if the scenario's "
                        "[autopilot.design] gives none (usv run passes the simulated environment's; default 0 0)")
    add_rerun_arguments(p)


def main(args: argparse.Namespace) -> int:
    from core.scenario import load_scenario

    from .setup import autopilot_setup

    bound = tuple(args.design_disturbance) if args.design_disturbance is not None else None
    if bound is not None and not all(math.isfinite(b) and b >= 0.0 for b in bound):
        raise ValueError(f"--design-disturbance must be two finite numbers >= 0, got {' '.join(map(str, bound))}")
    sc = autopilot_setup(load_scenario(args.scenario).autopilot_view(bound))
    view = sc.view
    # every input checked before a link is opened (each one line, exit 2)
    check_common(args)
    speedup = args.speedup
    nav_url = mavlink_url(args)
    gcs_url = instance_of(args).gcs_url if args.gcs is None else args.gcs
    if gcs_url != "none":
        check_url(gcs_url, "--gcs")
    if args.controller is not None:
        sc.make_controller(args.controller)            # an unknown name: its list of the known ones
    if args.mission is not None:
        from .runner import load_mission_file

        load_mission_file(args.mission)
    if args.params is not None and args.params.is_dir():
        raise ValueError(f"--params {args.params} is a folder, not a parameter file")
    if args.ready_file is not None and not args.ready_file.parent.is_dir():
        raise ValueError(f"--ready-file {args.ready_file}: no folder {args.ready_file.parent}")
    stop = StopFlag().install()
    # lockstep: the SITL's ticks are the clock (a paced lockstep is paced by the SITL)
    clock = LockstepClock() if args.lockstep else WallClock(speedup if speedup is not None else 1.0)
    rr_cfg = config_from_args(args, process="autopilot",
                              default_path=(args.out / "autopilot.rrd") if args.out is not None else None,
                              wall_time=not args.lockstep, n_thrusters=len(view.thrusters),
                              # real time: the loop never waits for its recording (a writer that
                              # falls behind drops, counted); lockstep: nothing is lost
                              on_full="wait" if args.lockstep else "drop",
                              meta_extra={"scenario": view.name, "controller": args.controller or view.controller,
                                          "t_final_s": args.tf or view.t_final_s, "steady_after_s": view.steady_after_s,
                                          "control_rate_hz": view.control_rate_hz,
                                          "mode": "lockstep" if args.lockstep else "realtime"})
    with contextlib.ExitStack() as stack:
        # what it reads is decoded, nothing else; the estimator keeps the state (no pymavlink bookkeeping)
        mav = stack.enter_context(MavlinkLink(nav_url, source_system=1, source_component=1, bookkeeping=False))
        mav.accept_only((*source_messages(view.nav_model), "HEARTBEAT"))
        if sc.config.nav_require_signed:
            # pymavlink checks the signatures (a wrong one is dropped); unsigned messages are let
            # through to the estimator, which refuses and counts them (docs/trust.md)
            mav.enable_signing(passphrase_key(sc.config.signing_passphrase), lambda _name: False)
        bus = stack.enter_context(open_can(args))
        bus.set_filters(message_filters(DECODED_DTIDS))   # what it decodes (in the kernel on SocketCAN)
        sink = stack.enter_context(RecordingSink(rr_cfg))
        gcs = tlog = None
        if gcs_url != "none":
            gcs = stack.enter_context(MavlinkLink(gcs_url, source_system=1, source_component=1))
            if sc.config.signing_passphrase:
                gcs.enable_signing(passphrase_key(sc.config.signing_passphrase), requires_signature)
            if args.out is not None:
                tlog = stack.enter_context(TlogWriter(args.out / "gcs.tlog"))
        runner = AutopilotRunner(sc, mav, bus, clock, args.controller, args.out, stop, sink=sink, t_final_s=args.tf,
                                 gcs=gcs, tlog=tlog, param_file=args.params, mission_file=args.mission)
        if args.ready_file is not None:
            args.ready_file.touch()
        return runner.run()

