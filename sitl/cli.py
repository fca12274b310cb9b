"""``python -m sitl`` (also ``usv sitl``): the SITL process's command line; opens the links and
hands them to ``sitl.runner.SitlRunner``."""

from __future__ import annotations

import argparse


from drivers.dronecan_codec import FORCE_COMMAND_DTID, RAW_COMMAND_DTID, message_filters
from drivers.mavlink_link import MavlinkLink
from core.recording_sink import RecordingSink, config_from_args
from drivers.rerun_sink import add_rerun_arguments
from drivers.signals import StopFlag
from core.process_args import add_process_arguments, check_common, mavlink_url, open_can


from pymavlink import mavutil

from .runner import SitlRunner


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_process_arguments(p, False, "MAVLink URL the sensor messages go to",
                          "step when the autopilot's command has arrived (default)", "step on the wall clock")
    p.add_argument("--tf", type=float, default=None, help="override the scenario's t_final_s")
    add_rerun_arguments(p)


def main(args: argparse.Namespace) -> int:
    from core.scenario import load_scenario

    from .setup import sitl_setup

    sc = sitl_setup(load_scenario(args.scenario).sitl_view())
    check_common(args)            # every input checked before a link is opened (each one line, exit 2)
    stop = StopFlag().install()
    rr_cfg = config_from_args(args, process="sitl",
                              default_path=(args.out / "sitl.rrd") if args.out is not None else None,
                              wall_time=not args.lockstep, blueprint=False, n_thrusters=len(sc.view.vessel.thrusters),
                              on_full="wait" if args.lockstep else "drop")   # as the autopilot's (autopilot/cli.py)
    nav_url = mavlink_url(args)
    with MavlinkLink(nav_url, source_system=1, source_component=mavutil.mavlink.MAV_COMP_ID_GPS) as mav, \
            open_can(args) as bus, RecordingSink(rr_cfg) as sink:
        bus.set_filters(message_filters([RAW_COMMAND_DTID, FORCE_COMMAND_DTID]))   # the actuator reads commands only
        runner = SitlRunner(sc, mav, bus, lockstep=args.lockstep, speedup=args.speedup, out_dir=args.out,
                            stop=stop, t_final_s=args.tf, sink=sink)
        return runner.run()

