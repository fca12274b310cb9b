"""``usv run [SCENARIO] [--lockstep | --realtime] [--speedup N] [--out DIR]``: the main job.

Starts the CAN transport (a python-can-remote server on 127.0.0.1), the autopilot and the
SITL as separate processes, runs headless to the end of the scenario, stops everything
(also on failure: no orphans; a message naming the process that failed and why; non-zero
exit), and writes into ``DIR``:

- ``summary.json``: ``scenario, controller, t_final_s, miac_x_m, miac_y_m,
  steady_max_error_m, saturated_fraction, loop {rate_hz, overruns, period_p99_s, ...},
  processes {name: exit code}`` plus latency and counters;
- ``can.asc``: every frame of the thruster bus (python-can ASCII log);
- ``autopilot.npz/.json``, ``sitl.npz/.json`` and each process's log.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from core.scenario import DEFAULT_SCENARIO
from tools.compose import load_composed


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO, help="scenario name or .toml path")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="lockstep", action="store_true", default=True,
                      help="SITL steps when the autopilot's command has arrived (default; deterministic)")
    mode.add_argument("--realtime", dest="lockstep", action="store_false", help="both processes on the wall clock")
    p.add_argument("--speedup", type=float, default=None,
                   help="--realtime: speed-up factor (default 1); --lockstep: at most N times real time, still "
                        "deterministic (default: as fast as the machine allows)")
    p.add_argument("--controller", default=None, help="override the scenario's controller")
    p.add_argument("--tf", type=float, default=None, help="override the scenario's t_final_s")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/run/SCENARIO)")
    p.add_argument("--wall-timeout", type=float, default=3600.0, help="give up after this many wall seconds")
    p.add_argument("--viewer", nargs="+", default=None, metavar=("spawn|connect", "URL"),
                   help="live Rerun view: 'spawn' a viewer, or 'connect URL' to one (the recording is written anyway)")
    p.add_argument("--no-rerun", action="store_true", help="no Rerun recording")
    p.add_argument("--mission", type=Path, default=None,
                   help="a mission (QGC WPL 110 or .plan) for the autopilot to follow in AUTO instead of the scenario's trajectory")
    p.add_argument("--gcs", default="udpout:127.0.0.1:14550",
                   help="the autopilot's ground-station link (MAVLink URL, or 'none'); its traffic goes to DIR/gcs.tlog")


def summarize(out: Path, scenario, codes: dict, tf: float) -> dict:
    ap = json.loads((out / "autopilot.json").read_text())
    doc: dict = {"scenario": scenario.name, "controller": ap["controller"], "mode": ap["mode"], "t_final_s": tf}
    doc.update(ap["tracking"])
    doc["steady_after_s"] = ap["steady_after_s"]
    doc["loop"] = ap["loop"]
    doc["latency_tick_to_can_s"] = ap["latency_tick_to_can_s"]
    doc["failsafe_steps"] = ap["counters"]["failsafe_steps"]
    doc["processes"] = codes
    sitl_json = out / "sitl.json"
    if sitl_json.exists():
        s = json.loads(sitl_json.read_text())
        doc["sitl"] = {"wall_s": s["wall_s"], "realtime_factor": s["realtime_factor"], "counters": s["counters"],
                       "can_decoder": s["can_decoder"]}
    doc["autopilot"] = {"mavlink": ap["mavlink"], "can_decoder": ap["can_decoder"], "events": ap["events"]}
    return doc


def _lockstep_check(out: Path) -> str | None:
    """A lockstep run where the SITL did not get a command every step has lost its lockstep
    (e.g. commands that never decoded): say so rather than report its numbers."""
    try:
        s = json.loads((out / "sitl.json").read_text())
    except (OSError, ValueError) as exc:
        return f"sitl wrote no readable sitl.json: {exc}"
    steps, got = s["steps"] - 1, s["counters"]["commands"]
    if got < steps or s["counters"]["free_running_steps"]:
        return (f"the SITL received {got} thruster commands for {steps} steps and ran "
                f"{s['counters']['free_running_steps']} steps without the autopilot; CAN decoder: {s['can_decoder']}, "
                f"last decode error: {s.get('can_decoder_last_error')}")
    return None


def _rerun_arguments(args: argparse.Namespace) -> list[str]:
    """The processes' Rerun options: one recording id for the run, the live view if asked."""
    if args.no_rerun:
        if args.viewer:
            raise ValueError("--viewer and --no-rerun exclude each other")
        return ["--no-rerun"]
    from drivers.rerun_sink import new_recording_id

    extra = ["--rerun-recording-id", new_recording_id()]
    if args.viewer:
        kind = args.viewer[0]
        if kind == "spawn" and len(args.viewer) == 1:
            url = _spawn_viewer()
        elif kind == "connect" and len(args.viewer) == 2:
            url = args.viewer[1]
        else:
            raise ValueError("--viewer takes 'spawn' or 'connect URL'")
        extra += ["--rerun-connect", url]
    return extra


def _spawn_viewer() -> str:
    """Start a Rerun viewer (left running for the user) and return its gRPC URL."""
    import subprocess

    from drivers.rerun_sink import DEFAULT_GRPC_URL, rerun_cli

    exe = rerun_cli()
    if exe is None:
        raise ValueError("--viewer spawn needs the 'rerun' viewer next to this Python (pip install rerun-sdk)")
    subprocess.Popen([str(exe)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                     start_new_session=True)
    return DEFAULT_GRPC_URL


def _merge(out: Path) -> Path:
    """autopilot.rrd + sitl.rrd -> run.rrd (one recording, one file to open with ``rerun``)."""
    from tools.recordings import merge_recordings

    parts = [p for p in (out / "autopilot.rrd", out / "sitl.rrd") if p.exists()]
    target = out / "run.rrd"
    merge_recordings(parts, target)
    for p in parts:
        p.unlink()
    return target


def main(args: argparse.Namespace) -> int:
    from drivers.can_bus import CanRemoteServer, find_free_port, open_bus
    from drivers.mavlink_link import free_udp_port
    from core.process_args import check_speedup, clock_name
    from tools.supervise import Supervisor, wait_for_file

    both = load_composed(args.scenario)      # every table of both parts checked now
    sc = both.scenario
    tf = sc.run_length_s(args.tf)
    check_speedup(args.speedup)
    if args.controller is not None:
        both.autopilot.make_controller(args.controller)  # unknown name -> clear error now
    if args.mission is not None:
        from autopilot.runner import load_mission_file

        load_mission_file(args.mission)      # a bad mission file -> clear error now
    rerun_args = _rerun_arguments(args)
    out: Path = args.out or Path("out") / "run" / sc.name
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("autopilot.ready", "summary.json", "sitl.json", "autopilot.json", "run.rrd", "autopilot.rrd", "sitl.rrd",
                  "gcs.tlog"):
        (out / stale).unlink(missing_ok=True)
    scenario_arg = sc.source if sc.source.endswith(".toml") else sc.name
    mav_port = free_udp_port()
    mode = ["--lockstep"] if args.lockstep else ["--realtime"]
    if args.speedup is not None:
        mode += ["--speedup", repr(args.speedup)]
    py = sys.executable
    print(f"usv run: {sc.description or sc.name} ({clock_name(args.lockstep, args.speedup)}, "
          f"t_f = {tf:g} s) -> {out}", file=sys.stderr)
    wall0 = time.monotonic()
    failure = None
    import can

    with CanRemoteServer(port=find_free_port()) as server, Supervisor(out) as sup:
        wires = ["--can-interface", "remote", "--can-channel", server.url]
        logger_bus = open_bus(server.client_config())
        can_log = can.Logger(str(out / "can.asc"))
        notifier = can.Notifier(logger_bus, [can_log], timeout=0.1)
        try:
            ap_argv = [py, "-m", "autopilot", scenario_arg, *mode, "--mavlink", f"udpin:127.0.0.1:{mav_port}",
                       *wires, "--out", str(out), "--ready-file", str(out / "autopilot.ready"), "--tf", repr(tf),
                       "--gcs", args.gcs, *rerun_args, "--design-disturbance", *map(repr, both.design_disturbance)]
            ap_argv += ["--mission", str(args.mission)] if args.mission else []
            if args.controller:
                ap_argv += ["--controller", args.controller]
            ap = sup.start("autopilot", ap_argv)
            wait_for_file(out / "autopilot.ready", ap, timeout_s=60.0)
            sitl = sup.start("sitl", [py, "-m", "sitl", scenario_arg, *mode, "--mavlink", f"udpout:127.0.0.1:{mav_port}",
                                      *wires, "--out", str(out), "--tf", repr(tf), *rerun_args])
            while True:
                if sitl.poll() is not None:
                    if sitl.returncode != 0:
                        failure = f"sitl exited with code {sitl.returncode}:\n{sitl.stderr_tail()}"
                    break
                if ap.poll() is not None:
                    failure = f"autopilot exited with code {ap.returncode} during the run:\n{ap.stderr_tail()}"
                    break
                if time.monotonic() - wall0 > args.wall_timeout:
                    failure = f"the run did not finish within --wall-timeout {args.wall_timeout:g} s"
                    break
                time.sleep(0.05)
            sup.stop("autopilot")
            sup.stop("sitl")
        finally:
            notifier.stop()
            can_log.stop()
            logger_bus.shutdown()
        codes = sup.exit_codes()
        # the transport must have lasted the whole run (it is stopped only now)
        codes["can_server"] = 0 if server.running else server.returncode
        if failure is None and not server.running:
            failure = f"the CAN server exited with code {server.returncode} during the run:\n{server.stderr_text()}"
    if failure is None and codes.get("autopilot") not in (0, None):
        failure = f"autopilot exited with code {codes['autopilot']} when stopped:\n{sup.children['autopilot'].stderr_tail()}"
    if failure is None and args.lockstep:
        failure = _lockstep_check(out)
    if failure is not None:
        print(f"usv run: FAILED: {failure}", file=sys.stderr)
        return 1
    doc = summarize(out, sc, codes, tf)
    if not args.no_rerun:
        doc["recording"] = str(_merge(out))
    doc["wall_s"] = time.monotonic() - wall0
    doc["speedup"] = args.speedup
    missed = doc["loop"]["missed"]
    if not args.lockstep and missed > 0.01 * (doc["loop"]["steps"] + missed):
        print(f"usv run: warning: the host did not keep up with {clock_name(False, args.speedup)}: {missed} control "
              f"steps missed (the boat ran on held commands meanwhile); --lockstep --speedup N keeps the pace "
              f"without losing steps", file=sys.stderr)
    (out / "summary.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    print(json.dumps({k: doc[k] for k in ("scenario", "controller", "t_final_s", "miac_x_m", "miac_y_m",
                                          "steady_max_error_m", "saturated_fraction")}, indent=2))
    return 0
