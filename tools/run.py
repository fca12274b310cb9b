"""``usv run [SCENARIO] [--lockstep | --realtime] [--speedup N] [--instance N] [--out DIR]``: the main job.

Takes an instance (``--instance N``, else the first free one: ``tools.instances``; every port
of the run is the instance's, + 10 N, ``core.instance``) and prints its ground-station
address; starts the CAN transport (``--can relay``: a python-can-remote server on
127.0.0.1; ``--can multicast``: none, a loopback multicast group), the autopilot and the
SITL as separate processes, runs headless to the end of the scenario and writes into ``DIR``:

- ``summary.json``: ``scenario, controller, t_final_s, miac_x_m, miac_y_m,
  steady_max_error_m, saturated_fraction, truth {the same from the SITL's truth}, loop
  {rate_hz, overruns, period_p99_s, ...}, status, failed_process, failure, signal,
  exit_code, t_reached_s, processes {name: exit code}, links {instance, gcs, navigation,
  can, can_transport}, gcs {url, seen [{system_id, first_seen_s, last_seen_s, ...}], link},
  outside_inputs {changed_run, counts, changes}`` plus latency and counters (strict JSON:
  a figure without a value is ``null``);
- ``run.rrd``: the processes' recordings merged, ``/meta/run`` saying how the run ended;
- ``can.asc``: every frame of the thruster bus (``drivers.can_bus.AscWriter``);
- ``autopilot.npz/.json``, ``sitl.npz/.json`` and each process's log.

Every ending keeps that record: a child's failure, SIGINT/SIGTERM/SIGHUP to ``usv run`` or a
Ctrl-C to its group stop the autopilot, the SITL, the CAN log and server in that order (no
orphans), then the record is written and one line printed. Exit codes: 0 completed, 1
failed, 2 bad input, 128 + N stopped by signal N (129 SIGHUP, 130 SIGINT, 143 SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from core.instance import MAX_INSTANCE, Instance
from core.recording import PATHS
from drivers import json_files
from core.scenario import DEFAULT_SCENARIO
from tools.compose import load_composed

#: ``--can``: how the two processes share the thruster bus
CAN_TRANSPORTS = ("relay", "multicast")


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
    p.add_argument("--viewer", nargs="+", default=None, metavar=("spawn|connect|web", "URL"),
                   help="live Rerun view: 'spawn' a viewer, 'connect URL' to one, or 'web [WEB_PORT [GRPC_PORT]]' to "
                        "serve the web viewer to browsers, here or on another computer (default ports 9090 9876; "
                        "its URL is printed; left running); the recording is written anyway")
    p.add_argument("--no-rerun", action="store_true", help="no Rerun recording")
    p.add_argument("--mission", type=Path, default=None,
                   help="a mission (QGC WPL 110 or .plan) for the autopilot to follow in AUTO instead of the scenario's "
                        "trajectory; a .plan's geoFence and rallyPoints are installed as the fence and rally points")
    p.add_argument("--params", type=Path, default=None,
                   help="the autopilot's parameter file (NAME VALUE lines, as MAVProxy's param save): loaded at "
                        "start, saved on change (e.g. FENCE_ENABLE 1)")
    p.add_argument("--gcs", default=None,
                   help="the autopilot's ground-station link (MAVLink URL, or 'none'; default: the instance's, "
                        "udpout:127.0.0.1:14550 + 10 N); its traffic goes to DIR/gcs.tlog")
    p.add_argument("--instance", type=int, default=None, metavar="N",
                   help=f"the run's ports, each + 10 N as ArduPilot's SITL (0 to {MAX_INSTANCE}; default: the first "
                        f"instance whose ports are free, printed)")
    p.add_argument("--no-calibrate", action="store_true",
                   help="--realtime --speedup N: run at N without first measuring which speed-up this host holds")
    p.add_argument("--can", choices=CAN_TRANSPORTS, default="multicast",
                   help="the thruster bus between the processes: 'multicast' (UDP multicast on the loopback "
                        "interface, no relay; default) or 'relay' (python-can-remote, a TCP relay process: the "
                        "transport for a bus on another host)")


#: exit codes of ``usv run``: 0 completed, 1 failed (a process failed or the run could not be
#: judged), 2 bad input (nothing started), 128 + N stopped by signal N: 129 SIGHUP, 130 SIGINT
#: (Ctrl-C), 143 SIGTERM
EXIT_FAILED = 1
EXIT_SIGNAL_BASE = 128


@dataclass
class Ending:
    """How a run ended: ``completed``, ``failed`` (``process`` names who, ``message`` how) or
    ``interrupted`` (by ``signal``)."""

    status: str = "completed"
    process: str | None = None
    message: str | None = None
    signal: str | None = None
    exit_code: int = 0
    log_tail: str | None = None

    def fail(self, process: str | None, message: str, log_tail: str | None = None) -> None:
        if self.status == "completed":
            self.status, self.process, self.message, self.exit_code = "failed", process, message, EXIT_FAILED
            self.log_tail = log_tail or None

    def interrupt(self, signum: int) -> None:
        self.status, self.signal = "interrupted", signal.Signals(signum).name
        self.exit_code = EXIT_SIGNAL_BASE + int(signum)


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def t_reached_s(out: Path) -> float | None:
    """The simulated time the run reached: the SITL's last step, else the autopilot's."""
    s, ap = _read_json(out / "sitl.json"), _read_json(out / "autopilot.json")
    if s is not None and s.get("steps"):
        return s["t_final_s"]
    return ap.get("t_last_s") if ap is not None else None


def summarize(out: Path, scenario, codes: dict, tf: float, ending: Ending | None = None) -> dict:
    """``summary.json``: the autopilot's figures (where it wrote them), the SITL's counters,
    how the run ended and every exit code."""
    ending = ending or Ending()
    ap = _read_json(out / "autopilot.json")
    doc: dict = {"scenario": scenario.name, "controller": ap["controller"] if ap else scenario.controller,
                 "mode": ap["mode"] if ap else None, "t_final_s": tf}
    if ap is not None:
        doc.update(ap["tracking"])
    doc["truth"] = None   # the same figures from the SITL's truth: filled in by _truth
    if ap is not None:
        doc["steady_after_s"] = ap["steady_after_s"]
        doc["loop"] = dict(ap["loop"])
        doc["latency_tick_to_can_s"] = ap["latency_tick_to_can_s"]
        doc["failsafe_steps"] = ap["counters"]["failsafe_steps"]
        doc["failsafes"] = ap.get("failsafes")   # per failsafe: entries, total_s, longest_s, active
    doc["status"] = ending.status
    doc["failed_process"] = ending.process
    doc["failure"] = ending.message
    if ending.log_tail:
        doc["failure_log_tail"] = ending.log_tail
    doc["signal"] = ending.signal
    doc["exit_code"] = ending.exit_code
    doc["t_reached_s"] = t_reached_s(out)
    doc["processes"] = codes
    doc["flight"] = _flight(out, scenario)
    s = _read_json(out / "sitl.json")
    if "loop" in doc:
        # each stage's cost per step [us], both processes (core.stage_times)
        doc["loop"]["stages_us"] = {"autopilot": doc["loop"].get("stages_us"),
                                    "sitl": (s or {}).get("loop", {}).get("stages_us")}
    if s is not None:
        doc["sitl"] = {"wall_s": s["wall_s"], "realtime_factor": s["realtime_factor"], "counters": s["counters"],
                       "can_decoder": s["can_decoder"]}
    # what the processes' recording writers dropped (a real-time loop never waits for them)
    doc["recording_drops"] = {name: part["recording"] for name, part in (("autopilot", ap), ("sitl", s))
                              if part is not None and "recording" in part}
    # CPU per step of each process's loop [us]: its control thread's, and the process's (+ recording writer)
    doc["cpu_us_per_step"] = {name: {k: round(1e6 * v / steps, 1) for k, v in part["loop_cpu_s"].items()}
                              for name, part, steps in (("autopilot", ap, (ap or {}).get("loop", {}).get("steps")),
                                                        ("sitl", s, (s or {}).get("steps")))
                              if part is not None and part.get("loop_cpu_s") and steps}
    if ap is not None:
        # who was heard on the ground-station link, and every change an outside input made
        doc["gcs"] = {"url": ap.get("gcs_url"), "local_address": ap.get("gcs_local_address"),
                      "seen": ap.get("gcs_seen", []), "link": ap.get("gcs")}
        doc["outside_inputs"] = ap.get("outside_inputs")
        doc["autopilot"] = {"mavlink": ap["mavlink"], "can_decoder": ap["can_decoder"], "events": ap["events"],
                            "navigation": ap.get("navigation"), "trust": ap.get("trust")}
    return doc


def _flight(out: Path, scenario) -> dict | None:
    """How the run was flown (``tools.flight``: yaw rate, yaw-rate demand, yaw moment at its
    limit, reversals, energy, admissible), from the logs; None where they are missing."""
    from tools import flight

    try:
        return flight.from_logs(out, scenario.vessel)
    except Exception as exc:  # noqa: BLE001 - a report figure never loses the summary
        return {"error": _one_line(f"{type(exc).__name__}: {exc}")[:300]}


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


def _rerun_arguments(args: argparse.Namespace, inst: Instance) -> list[str]:
    """The processes' Rerun options: one recording id for the run, the live view if asked
    (a spawned viewer or the web viewer on the instance's ports)."""
    if args.no_rerun:
        if args.viewer:
            raise ValueError("--viewer and --no-rerun exclude each other")
        return ["--no-rerun"]
    from drivers.rerun_sink import new_recording_id

    extra = ["--rerun-recording-id", new_recording_id()]
    if args.viewer:
        kind = args.viewer[0]
        if kind == "spawn" and len(args.viewer) == 1:
            url = _spawn_viewer(inst.grpc_port)
        elif kind == "connect" and len(args.viewer) == 2:
            url = args.viewer[1]
        elif kind == "web":
            from tools.web_viewer import serve

            url = serve((), args.viewer[1:], "usv run", detach=True,    # left running, as spawn's viewer
                        default_ports=(inst.web_port, inst.grpc_port)).grpc_url
        else:
            raise ValueError("--viewer takes 'spawn', 'connect URL' or 'web [WEB_PORT [GRPC_PORT]]'")
        extra += ["--rerun-connect", url]
    return extra


def _spawn_viewer(port: int) -> str:
    """Start a Rerun viewer listening on gRPC ``port`` (left running for the user) and return its URL."""
    import subprocess

    from drivers.rerun_sink import rerun_cli

    exe = rerun_cli()
    if exe is None:
        raise ValueError("--viewer spawn needs the 'rerun' viewer next to this Python (pip install rerun-sdk)")
    subprocess.Popen([str(exe), "--port", str(port)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True)
    return f"rerun+http://127.0.0.1:{port}/proxy"


def _merge(out: Path, extra: tuple[Path, ...] = (), salvage: bool = False) -> Path:
    """autopilot.rrd + sitl.rrd (+ ``extra``) -> run.rrd (one recording, one file to open with
    ``rerun``). ``salvage``: keep what precedes the damage of a part cut short (a process
    killed before it closed its recording)."""
    from tools.recordings import merge_recordings

    parts = [p for p in (out / "autopilot.rrd", out / "sitl.rrd", *extra) if p.exists()]
    target = out / "run.rrd"
    merge_recordings(parts, target, continue_on_error=salvage)
    for p in parts:
        p.unlink()
    return target


def _record_ending(out: Path, recording_id: str, doc: dict) -> Path:
    """The run's own part of the recording: ``/meta/run`` holds how it ended (status, the
    process that failed, exit codes, simulated time reached) and how it was flown
    (``flight``); ``usv review`` shows it."""
    from core.recording_sink import RecordingConfig, RecordingSink

    path = out / "usv_run.rrd"
    keys = ("status", "failed_process", "failure", "signal", "exit_code", "t_reached_s", "t_final_s", "processes",
            "flight", "loop")
    with RecordingSink(RecordingConfig(path=path, recording_id=recording_id, process="run", blueprint=False,
                                       meta_extra={k: doc.get(k) for k in keys})):
        pass
    return path


def _truth(out: Path, recording: str | None) -> dict | None:
    """The tracking figures from the SITL's truth (reporting only): from the per-step logs of
    a lockstep run or the wall-stamped ones of a real-time run, else from the recording (a
    process that was killed before it wrote its log)."""
    import warnings

    from core.metrics import steady_start
    from tools import truth

    ap = _read_json(out / "autopilot.json")
    try:
        if ap is not None and ap.get("t_start_s") is not None \
                and (out / "autopilot.npz").exists() and (out / "sitl.npz").exists():
            logs = (out / "autopilot.npz", out / "sitl.npz", ap["t_start_s"], ap["steady_after_s"])
            if ap["mode"] == "lockstep":
                return truth.from_logs(*logs)
            if (found := truth.from_wall_logs(*logs)) is not None:
                return found
        if recording is None:
            return None
        from tools.review_data import load_recording

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # an incomplete recording: summary.json says why
            rec = load_recording(recording)
        ref = rec.series.get(PATHS.reference_x)
        if ap is not None and ap.get("t_start_s") is not None:
            origin, steady = ap["t_start_s"], ap["steady_after_s"]
        elif ref is not None and len(ref):
            meta = rec.meta.get("autopilot", {})
            origin = float(ref.t[0])
            steady = steady_start(float(meta.get("steady_after_s", math.inf)), float(meta.get("t_final_s", math.inf)))
        else:
            return None
        return truth.from_recording(rec, steady, origin)
    except (OSError, ValueError, KeyError) as exc:
        return {"error": _one_line(str(exc))[:300]}


class _Children:
    """The CAN server, its frame log and the two processes of one run, stopped in order
    whatever happens: autopilot, SITL, the CAN log (``can.asc`` closed), the CAN server."""

    def __init__(self, out: Path, ending: Ending, inst: Instance, transport: str = "relay") -> None:
        from tools.supervise import Supervisor

        self.out = out
        self.instance = inst
        self.transport = transport
        self.ending = ending
        self.sup = Supervisor(out)
        self.server = None
        self._log = None          # (bus, notifier, logger)
        self.codes: dict = {}

    def start_bus(self) -> list[str]:
        """The run's thruster bus (the instance's relay or multicast group), its frame log;
        the processes' CAN arguments."""
        import can

        from drivers.can_bus import CanConfig, CanRemoteServer, open_bus, open_logger

        if self.transport == "multicast":
            cfg = CanConfig("udp_multicast", self.instance.can_multicast_channel)
        else:
            self.server = CanRemoteServer(port=self.instance.can_relay_port).start()
            cfg = self.server.client_config()
        bus = open_bus(cfg)
        logger = open_logger(self.out / "can.asc")
        self._log = (bus, can.Notifier(bus, [logger], timeout=0.1), logger)
        return ["--can-interface", cfg.interface, "--can-channel", cfg.channel]

    def close(self) -> dict:
        """Stop everything in order; every exit code (None: never started)."""
        for name in ("autopilot", "sitl"):
            if name in self.sup.children:
                self.sup.stop(name)
        self.sup.close()
        if self._log is not None:
            bus, notifier, logger = self._log
            for close in (notifier.stop, logger.stop, bus.shutdown):
                try:
                    close()
                except Exception:  # noqa: BLE001 - a bus whose server is gone: the log is closed anyway
                    pass
        codes = self.sup.exit_codes()
        if self.server is not None:
            # the transport must have lasted the whole run (it is stopped only now)
            codes["can_server"] = 0 if self.server.running else self.server.returncode
            if codes["can_server"] != 0:
                self.ending.fail("can_server", f"the CAN server exited with code {codes['can_server']} during the run",
                                 self.server.stderr_text()[-2000:])
            self.server.close()
        return codes


def _one_line(text: str) -> str:
    return " ".join(text.split())


def main(args: argparse.Namespace) -> int:
    from drivers.mavlink_link import check_url
    from drivers.signals import StopFlag
    from core.instance import check_instance
    from core.process_args import check_out_folder, check_speedup, clock_name
    from tools.instances import claim

    both = load_composed(args.scenario)      # every table of both parts checked now
    sc = both.scenario
    tf = sc.run_length_s(args.tf)
    check_speedup(args.speedup)
    if args.gcs is not None and args.gcs != "none":
        check_url(args.gcs, "--gcs")
    if args.instance is not None:
        check_instance(args.instance)
    if not (args.wall_timeout > 0 and math.isfinite(args.wall_timeout)):
        raise ValueError(f"--wall-timeout must be a positive number of seconds, got {args.wall_timeout:g}")
    if args.controller is not None:
        both.autopilot.make_controller(args.controller)  # unknown name -> clear error now
    if args.mission is not None:
        from autopilot.runner import load_mission_file

        load_mission_file(args.mission)      # a bad mission file -> clear error now
    if args.params is not None and args.params.is_dir():
        raise ValueError(f"--params {args.params} is a folder, not a parameter file")
    check_out_folder(args.out)
    calibration = None
    if not args.lockstep and args.speedup is not None and args.speedup > 1.0 and not args.no_calibrate:
        calibration = calibrate(args, sc)
        print(calibration["line"], file=sys.stderr)     # one line: the speed-up this host holds, and the one run
        args.speedup = calibration["speedup"]
    args.calibration = calibration
    needs = ("navigation",) + (("can_relay",) if args.can == "relay" else ()) \
        + (("web", "grpc") if args.viewer and args.viewer[0] == "web" and len(args.viewer) == 1 else ()) \
        + (("grpc",) if args.viewer == ["spawn"] else ())
    with claim(args.instance, needs) as held:          # the run's ports, until its record is written
        inst = held.instance
        gcs_url = inst.gcs_url if args.gcs is None else args.gcs
        rerun_args = _rerun_arguments(args, inst)
        out: Path = args.out or Path("out") / "run" / sc.name
        out.mkdir(parents=True, exist_ok=True)
        for stale in ("autopilot.ready", "summary.json", "sitl.json", "autopilot.json", "run.rrd", "autopilot.rrd",
                      "sitl.rrd", "usv_run.rrd", "gcs.tlog", "autopilot.npz", "sitl.npz"):
            (out / stale).unlink(missing_ok=True)
        taken = f" (instance{'s' if len(held.skipped) > 1 else ''} {', '.join(map(str, held.skipped))} in use)" \
            if held.skipped else ""
        print(f"usv run: {sc.description or sc.name} ({clock_name(args.lockstep, args.speedup)}, "
              f"t_f = {tf:g} s) -> {out}", file=sys.stderr)
        print(f"usv run: instance {inst.n}{taken}: ground station {gcs_url}"
              + (f" (mavproxy.py --master=udpin:127.0.0.1:{inst.gcs_port}; QGroundControl: UDP port {inst.gcs_port})"
                 if args.gcs is None else ""), file=sys.stderr)
        links = {"instance": inst.n, "gcs": gcs_url, "navigation": inst.navigation_url(True),
                 "can": inst.can_multicast_channel if args.can == "multicast" else inst.can_relay_url,
                 "can_transport": args.can}
        wall0 = time.monotonic()
        ending = Ending()
        # SIGINT (Ctrl-C), SIGTERM, SIGHUP: the run stops and its record is kept
        with StopFlag().install() as stop:
            children = _Children(out, ending, inst, args.can)
            try:
                _supervise(args, both, tf, out, rerun_args, children, stop, ending, wall0, links)
            finally:
                codes = children.close()
            if stop.signum is not None:
                ending.interrupt(stop.signum)
            if ending.status == "completed" and codes.get("autopilot") not in (0, None):
                ending.fail("autopilot", f"autopilot exited with code {codes['autopilot']} when stopped",
                            children.sup.children["autopilot"].stderr_tail())
            if ending.status == "completed" and not (out / "autopilot.json").exists():
                ending.fail("autopilot", "the autopilot wrote no autopilot.json")
            if ending.status == "completed" and args.lockstep:
                if (problem := _lockstep_check(out)) is not None:
                    ending.fail(None, problem)
            return _keep_record(args, sc, tf, out, rerun_args, codes, ending, wall0, links)


def _supervise(args, both, tf: float, out: Path, rerun_args: list[str], children: _Children, stop, ending: Ending,
               wall0: float, links: dict) -> None:
    """Start the CAN server, the autopilot and the SITL; watch them until the SITL ends, one
    fails, the wall timeout passes or a signal comes (``ending`` says which)."""
    from drivers.can_bus import CanOpenError, CanRemoteServerError
    from tools.supervise import ChildError, wait_for_file

    sc = both.scenario
    scenario_arg = sc.source if sc.source.endswith(".toml") else sc.name
    inst = children.instance
    mode = ["--lockstep"] if args.lockstep else ["--realtime"]
    if args.speedup is not None:
        mode += ["--speedup", repr(args.speedup)]
    py = sys.executable
    try:
        wires = children.start_bus()
    except (CanRemoteServerError, CanOpenError) as exc:
        ending.fail("can_server" if args.can == "relay" else "can_bus", _one_line(str(exc))[:300])
        return
    if stop.stop:
        return
    sup = children.sup
    ap_argv = [py, "-m", "autopilot", scenario_arg, *mode, "--instance", str(inst.n), "--mavlink", links["navigation"],
               *wires, "--out", str(out), "--ready-file", str(out / "autopilot.ready"), "--tf", repr(tf),
               "--gcs", links["gcs"], *rerun_args, "--design-disturbance", *map(repr, both.design_disturbance)]
    ap_argv += ["--mission", str(args.mission)] if args.mission else []
    ap_argv += ["--params", str(args.params)] if args.params else []
    if args.controller:
        ap_argv += ["--controller", args.controller]
    ap = sup.start("autopilot", ap_argv)
    try:
        if not wait_for_file(out / "autopilot.ready", ap, timeout_s=60.0, cancelled=lambda: stop.stop):
            return
    except ChildError as exc:
        tail = exc.child.stderr_tail()
        if exc.child.returncode == 2 and tail:   # an input only the autopilot could check: its one line
            ending.fail("autopilot", tail.splitlines()[-1], tail)
            ending.exit_code = 2
        else:
            ending.fail("autopilot", f"autopilot {exc.what}", tail)
        return
    sitl = sup.start("sitl", [py, "-m", "sitl", scenario_arg, *mode, "--instance", str(inst.n),
                              "--mavlink", inst.navigation_url(False), *wires, "--out", str(out), "--tf", repr(tf), *rerun_args])
    from tools.progress import TlogRunProgress

    progress = TlogRunProgress(out / "gcs.tlog", tf)   # sim time, real-time factor, error: from the GCS log
    try:
        _watch(args, sitl, ap, children, stop, ending, wall0, out, progress)
    finally:
        progress.close()


def _watch(args, sitl, ap, children: _Children, stop, ending: Ending, wall0: float, out: Path, progress) -> None:
    while not stop.stop:
        progress.poll()
        if sitl.poll() is not None:
            if sitl.returncode != 0:
                ending.fail("sitl", f"sitl exited with code {sitl.returncode}", sitl.stderr_tail())
            elif (s := _read_json(out / "sitl.json")) is not None and not s.get("completed", True):
                ending.fail("sitl", f"sitl was stopped by {s.get('stopped_by')} at t = {s['t_final_s']:.2f} s, "
                                    f"before the end of the run", sitl.stderr_tail())
            return
        if ap.poll() is not None:
            ending.fail("autopilot", f"autopilot exited with code {ap.returncode} during the run", ap.stderr_tail())
            return
        if children.server is not None and not children.server.running:
            ending.fail("can_server", f"the CAN server exited with code {children.server.returncode} during the run",
                        children.server.stderr_text()[-2000:])
            return
        if time.monotonic() - wall0 > args.wall_timeout:
            ending.fail(None, f"the run did not finish within --wall-timeout {args.wall_timeout:g} s")
            return
        time.sleep(0.05)


def _keep_record(args, sc, tf: float, out: Path, rerun_args: list[str], codes: dict, ending: Ending,
                 wall0: float, links: dict) -> int:
    """summary.json and run.rrd for every ending; one line (or the figures) to the user."""
    from core.process_args import clock_name

    doc = summarize(out, sc, codes, tf, ending)
    doc["links"] = links
    if not args.no_rerun:
        recording_id = rerun_args[rerun_args.index("--rerun-recording-id") + 1]
        try:
            extra = (_record_ending(out, recording_id, doc),)
            doc["recording"] = str(_merge(out, extra, salvage=ending.status != "completed"))
        except Exception as exc:  # noqa: BLE001 - the summary is written whatever the merge did
            doc["recording"] = None
            doc["recording_error"] = _one_line(str(exc))[:500]
            if ending.status == "completed":
                ending.fail(None, f"the recording could not be merged: {doc['recording_error']}")
                doc.update(status=ending.status, failure=ending.message, exit_code=ending.exit_code)
    doc["truth"] = _truth(out, doc.get("recording"))
    doc["wall_s"] = time.monotonic() - wall0
    doc["speedup"] = args.speedup
    if getattr(args, "calibration", None) is not None:
        doc["calibration"] = {k: v for k, v in args.calibration.items() if k != "line"}
    json_files.write(out / "summary.json", doc)
    where = f"record in {out} (summary.json{', run.rrd' if doc.get('recording') else ''})"
    t_reached = doc["t_reached_s"]
    at = f" at t = {t_reached:.2f} s" if t_reached is not None else ""
    if ending.status == "interrupted":
        print(f"usv run: interrupted by {ending.signal}{at}; {where}", file=sys.stderr)
        return ending.exit_code
    if ending.status == "failed":
        log = f"; its log: {out / (ending.process + '.log')}" if ending.process in ("autopilot", "sitl") else ""
        print(f"usv run: FAILED{at}: {_one_line(ending.message)}{log}; {where}", file=sys.stderr)
        return ending.exit_code
    print(json_files.dumps({k: doc[k] for k in ("scenario", "controller", "t_final_s", "miac_x_m", "miac_y_m",
                                                "steady_max_error_m", "saturated_fraction")}))
    if (line := missed_line(doc, clock_name(args.lockstep, args.speedup))) is not None:
        print(line, file=sys.stderr)     # the last line: a run that lost steps says so
    return 0


#: wall seconds of each real-time probe of ``calibrate``, at most this many probes, and the
#: missed fraction a speed-up may lose and still count as held
PROBE_WALL_S = 3.0
MAX_PROBES = 3
HELD_MISSED_FRACTION = 0.001


def next_speedup(speedup: float, missed_fraction: float) -> float:
    """The speed-up to probe after one that missed ``missed_fraction`` of its steps: what it
    kept up with (``1 - missed``), with a fifth in hand; one decimal, at least 1."""
    return max(1.0, math.floor(10.0 * speedup * (1.0 - missed_fraction) * 0.8) / 10.0)


def calibrate(args: argparse.Namespace, sc) -> dict:
    """Which speed-up this host holds for ``usv run --realtime --speedup N``, measured: a
    real-time probe of ``PROBE_WALL_S`` wall seconds at N (the same scenario, controller,
    recording and transport; no ground station; its own instance); while it misses more than
    ``HELD_MISSED_FRACTION`` of its steps, a probe at ``next_speedup`` (at most ``MAX_PROBES``).
    The line says which speed-up is run, and the probes that found it."""
    import contextlib
    import tempfile

    requested = float(args.speedup)
    speedup = requested
    probes: list[dict] = []
    for _ in range(MAX_PROBES):
        argv = [sc.source if sc.source.endswith(".toml") else sc.name, "--realtime", "--speedup", repr(speedup),
                "--tf", repr(round(PROBE_WALL_S * speedup, 3)), "--gcs", "none", "--can", args.can, "--no-calibrate"]
        argv += ["--controller", args.controller] if args.controller else []
        argv += ["--no-rerun"] if args.no_rerun else []
        loop = None
        with tempfile.TemporaryDirectory(prefix="usv-calibrate-") as tmp:
            try:
                with open(os.devnull, "w") as null, contextlib.redirect_stdout(null), \
                        contextlib.redirect_stderr(null):
                    code = main(add_parsed([*argv, "--out", tmp]))
                if code == 0:
                    loop = json.loads((Path(tmp) / "summary.json").read_text())["loop"]
            except Exception:  # noqa: BLE001 - a probe that failed leaves the speed-up as it is
                loop = None
        if loop is None:
            break
        due = loop["steps"] + loop["missed"]
        missed = loop["missed"] / due if due else 1.0
        probes.append({"speedup": speedup, "steps": loop["steps"], "missed": loop["missed"],
                       "step_p99_s": loop.get("step_p99_s")})
        if missed <= HELD_MISSED_FRACTION or speedup <= 1.0:
            break
        speedup = next_speedup(speedup, missed)
    if not probes:
        return {"requested": requested, "speedup": requested, "probes": [],
                "line": f"usv run: x{requested:g} real time (the calibration probe failed: not checked)"}
    for pr in probes:
        pr["missed_fraction"] = pr["missed"] / max(1, pr["steps"] + pr["missed"])
    kept = [pr for pr in probes if pr["missed_fraction"] <= HELD_MISSED_FRACTION]
    # the fastest probe that kept up; if none did, the one that lost the smallest share
    held = kept[0] if kept else min(probes, key=lambda pr: (pr["missed_fraction"], -pr["speedup"]))
    tried = "; ".join(f"x{pr['speedup']:g} missed {pr['missed']} of {pr['steps'] + pr['missed']}" for pr in probes)
    why = f"{PROBE_WALL_S:g} s real-time probes: {tried}"
    if not kept:
        line = f"usv run: this host keeps up with no speed-up it tried ({why}): running at x{held['speedup']:g}, " \
               f"which lost the fewest steps"
    elif held["speedup"] < requested:
        line = f"usv run: this host holds x{held['speedup']:g} real time, not x{requested:g} ({why}): " \
               f"running at x{held['speedup']:g}"
    else:
        line = f"usv run: x{requested:g} real time: this host keeps up ({why})"
    return {"requested": requested, "speedup": held["speedup"], "probes": probes, "line": line}


def add_parsed(argv: list[str]) -> argparse.Namespace:
    """``usv run ARGV``'s parsed arguments."""
    p = argparse.ArgumentParser(prog="usv run")
    add_arguments(p)
    return p.parse_args(argv)


def missed_line(doc: dict, clock: str) -> str | None:
    """``usv run: N of M control steps missed ...`` for a run that missed steps, else None."""
    loop = doc.get("loop") or {}
    missed = loop.get("missed") or 0
    if not missed:
        return None
    due = loop.get("steps", 0) + missed
    return (f"usv run: {missed} of {due} control steps missed ({100.0 * missed / due:.2f} %, {clock}): the boat ran "
            f"on held commands meanwhile; --lockstep --speedup N keeps the pace without losing steps")
