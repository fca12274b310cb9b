"""Bad input gets one clear line, everywhere (issue 19, item 2): every entry point (each ``usv``
subcommand, ``python -m autopilot``, ``python -m sitl``, ``python -m tools.browser``, each
scenario table) refuses a bad value before it starts anything, with one line that names what
the user wrote, the flag or the file and key, and exit code 2; every inbound MAVLink message
has a bad case answered with its NACK / result code."""

from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as m2

from autopilot.cli import add_arguments as autopilot_arguments
from autopilot.cli import main as autopilot_main
from core.process_args import run_process
from mavlink_wire import GCS, VEHICLE, carry, encoder
from tools.cli import main as usv


@pytest.fixture
def files(tmp_path) -> Path:
    (tmp_path / "bad.toml").write_text("not = [toml\n")
    (tmp_path / "bad.rrd").write_text("garbage\n")
    (tmp_path / "bad.waypoints").write_text("QGC WPL 110\nnonsense\n")
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "a_file").write_text("")
    return tmp_path


def _one_line_error(capsys, prog: str) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith(f"{prog}: error: "), err
    return err[0]


# (argv, what the line must say); {d} is a folder with bad files in it
USV_CASES = [
    (["run", "nosuch"], "unknown scenario 'nosuch' (shipped: "),
    (["run", "{d}/missing.toml"], "cannot read scenario file {d}/missing.toml: No such file"),
    (["run", "{d}/bad.toml"], "{d}/bad.toml: not valid TOML"),
    (["run", "--speedup", "0"], "--speedup must be a positive number, got 0.0"),
    (["run", "--speedup", "nan"], "--speedup must be a positive number, got nan"),
    (["run", "--controller", "nope"], "unknown controller 'nope' (known: asmc"),
    (["run", "--tf", "-1"], "--tf must be a positive number of seconds up to 1e+06, got -1.0"),
    (["run", "--tf", "inf"], "--tf must be a positive number of seconds up to 1e+06, got inf"),
    (["run", "--out", "{d}/a_file"], "--out {d}/a_file is a file, not a folder"),
    (["run", "--wall-timeout", "0"], "--wall-timeout must be a positive number of seconds, got 0"),
    (["run", "--viewer", "bogus"], "--viewer takes 'spawn', 'connect URL' or 'web"),
    (["run", "--viewer", "spawn", "--no-rerun"], "--viewer and --no-rerun exclude each other"),
    (["run", "--viewer", "web", "99999"], "--viewer web: a port is in 1..65535, got '99999'"),
    (
        ["run", "--mission", "{d}/missing.plan"],
        "--mission {d}/missing.plan: cannot read: No such file",
    ),
    (
        ["run", "--mission", "{d}/bad.waypoints"],
        "--mission {d}/bad.waypoints:2: expected 12 fields",
    ),
    (
        ["run", "--params", "{d}/a_folder"],
        "--params {d}/a_folder is a folder, not a parameter file",
    ),
    (["run", "--gcs", "bogus"], "--gcs 'bogus' is not a MAVLink connection"),
    (
        ["run", "--gcs", "udpout:host:99999"],
        "--gcs 'udpout:host:99999' is not a MAVLink connection",
    ),
    (["run", "--instance", "100"], "--instance must be an integer in [0, 99], got 100"),
    (["review", "{d}/missing.rrd"], "{d}/missing.rrd: no such file"),
    (["review", "{d}/bad.rrd"], "{d}/bad.rrd: not a Rerun .rrd file"),
    (["review", "{d}/bad.rrd", "--web", "x"], "--web: a port is a number, got 'x'"),
    (["reproduce", "--tf", "nan"], "--tf must be a positive number of seconds up to 1e+06, got nan"),
    (["reproduce", "--out", "{d}/a_file"], "--out {d}/a_file is a file, not a folder"),
    (["sweep", "nosuch"], "unknown scenario 'nosuch'"),
    (["sweep", "--set", "x"], "--set: expected KEY=..., got 'x'"),
    (
        ["sweep", "--set", "trajectory.nope=1"],
        "unknown field [trajectory].nope for type 'paper_circle'",
    ),
    (
        ["sweep", "otter_circle", "--set", "trajectory.speed_mps=-1.2"],
        "[trajectory].speed_mps must be > 0 m/s, got -1.2 (the direction is clockwise",
    ),
    (
        ["sweep", "otter_circle", "--set", "trajectory.speed_mps=0"],
        "[trajectory].speed_mps must be > 0 m/s, got 0",
    ),
    (["sweep", "--workers", "0"], "--workers must be >= 1"),
    (["sweep", "--threshold", "bogus"], "--threshold: expected METRIC<VALUE, got 'bogus'"),
    (["sweep", "--vary", "seed=uniform:1"], "--vary seed: uniform needs two finite numbers"),
    (["bench", "--steps", "5"], "--steps must be >= 100, got 5"),
    (["bench", "--sweep-cases", "-1"], "--sweep-cases must be >= 0"),
    (["bench", "--lockstep-tf", "0"], "--lockstep-tf must be a number of seconds > 0, got 0"),
    (
        ["bench", "--memory-tf", "nan"],
        "--memory-tf must be a number of seconds >= 0 (0 skips it), got nan",
    ),
    (["baselines", "--only", "x"], "unknown baseline 'x' (known: reproduce"),
    (["baselines", "--dir", "{d}/a_file"], "--dir {d}/a_file is a file, not a folder"),
    (["sitl", "nosuch"], "unknown scenario 'nosuch'"),
    (["sitl", "--speedup", "-2"], "--speedup must be a positive number, got -2.0"),
    (["sitl", "--tf", "0"], "--tf must be a positive number of seconds, got 0"),
    (["sitl", "--mavlink", "bogus"], "--mavlink 'bogus' is not a MAVLink connection"),
    (
        ["sitl", "--can-interface", "bogus"],
        "--can-interface 'bogus' is not a python-can interface (known: ",
    ),
    (
        ["sitl", "--can-interface", "udp_multicast", "--can-channel", "1.2.3.4"],
        "udp_multicast channel '1.2.3.4' is not GROUP:PORT with an IPv4 multicast GROUP",
    ),
    (["sitl", "--instance", "200"], "--instance must be an integer in [0, 99], got 200"),
    (["sitl", "--rerun", "{d}/a_folder"], "--rerun {d}/a_folder is a folder, not a .rrd file"),
    (["autopilot", "--controller", "nope"], "unknown controller 'nope'"),
    (["autopilot", "--gcs", "bogus"], "--gcs 'bogus' is not a MAVLink connection"),
    (
        ["autopilot", "--design-disturbance", "-1", "0"],
        "--design-disturbance must be two finite numbers >= 0",
    ),
    (["autopilot", "--mission", "{d}/missing.plan"], "--mission {d}/missing.plan: cannot read"),
    (["autopilot", "--params", "{d}/a_folder"], "--params {d}/a_folder is a folder"),
    (["autopilot", "--rerun-connect", "bogus"], "--rerun-connect 'bogus' is not a viewer's URL"),
    (["autopilot", "--ready-file", "{d}/nodir/x"], "--ready-file {d}/nodir/x: no folder {d}/nodir"),
    (
        ["autopilot", "--can-interface", "socketcan"],
        "--can-interface socketcan needs --can-channel",
    ),
]


@pytest.mark.parametrize("argv, says", USV_CASES, ids=[" ".join(a) for a, _ in USV_CASES])
def test_every_usv_subcommand_refuses_bad_input_in_one_line_with_exit_2(argv, says, files, capsys):
    argv = [a.format(d=files) for a in argv]
    assert usv(argv) == 2
    line = _one_line_error(capsys, f"usv {argv[0]}")
    assert says.format(d=files) in line, line


def test_a_misspelt_option_gets_the_subcommands_usage_and_the_option_meant(capsys):
    """Was the top-level usage: ``usv run --controler x`` now shows ``usv run``'s."""
    with pytest.raises(SystemExit) as info:
        usv(["run", "--controler", "asmc"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: usv run ") and "--controller CONTROLLER" in err
    assert err.strip().splitlines()[-1] == (
        "usv run: error: unrecognized arguments: --controler (did you mean --controller?)"
    )
    with pytest.raises(SystemExit):
        run_process(
            "autopilot", "USV autopilot", autopilot_arguments, autopilot_main, ["--tff", "5"]
        )
    assert (
        capsys.readouterr().err.strip().splitlines()[-1]
        == "python -m autopilot: error: unrecognized arguments: --tff (did you mean --tf?)"
    )


def test_python_m_autopilot_and_sitl_say_the_same_as_usv(capsys):
    from sitl.cli import add_arguments as sitl_arguments
    from sitl.cli import main as sitl_main

    assert run_process("sitl", "SITL", sitl_arguments, sitl_main, ["--speedup", "-2"]) == 2
    assert _one_line_error(capsys, "sitl").endswith("--speedup must be a positive number, got -2.0")
    assert (
        run_process(
            "autopilot", "USV autopilot", autopilot_arguments, autopilot_main, ["--tf", "-3"]
        )
        == 2
    )
    assert _one_line_error(capsys, "autopilot").endswith(
        "--tf must be a positive number of seconds, got -3"
    )


def test_a_missing_can_bus_says_how_to_get_one(capsys):
    """Were a 37-line (SocketCAN) and a 53-line (no relay) traceback."""
    from drivers.can_bus import find_free_port
    from drivers.mavlink_link import free_udp_port
    from sitl.cli import add_arguments as sitl_arguments
    from sitl.cli import main as sitl_main

    port = find_free_port()
    argv = [
        "--can-interface",
        "remote",
        "--can-channel",
        f"ws://127.0.0.1:{port}/",
        "--mavlink",
        "udpout:127.0.0.1:9",
        "--no-rerun",
    ]
    assert run_process("sitl", "SITL", sitl_arguments, sitl_main, argv) == 2
    line = _one_line_error(capsys, "sitl")
    assert (
        f"no CAN relay answers at ws://127.0.0.1:{port}/: start one with 'python -m can_remote"
        in line
    )
    assert f"-p {port}'" in line and "--can-interface udp_multicast" in line
    argv = [
        "--can-interface",
        "socketcan",
        "--can-channel",
        "can0",
        "--mavlink",
        f"udpin:127.0.0.1:{free_udp_port()}",
        "--gcs",
        "none",
        "--no-rerun",
    ]
    assert run_process("autopilot", "USV autopilot", autopilot_arguments, autopilot_main, argv) == 2
    line = _one_line_error(capsys, "autopilot")
    assert "cannot open CAN bus socketcan can0" in line and "vcan0" in line


def test_the_browser_without_chromium_is_one_line(monkeypatch, capsys, tmp_path):
    from tools import browser

    monkeypatch.setattr(browser, "find_chromium", lambda: None)
    assert browser.main(["http://localhost:9090/", str(tmp_path / "x.png"), "--wait", "0"]) == 2
    assert _one_line_error(capsys, "python -m tools.browser").endswith(
        "no Chromium found (apt-get install chromium, or set CHROMIUM)"
    )
    with pytest.raises(SystemExit):
        browser.main(["http://x/", str(tmp_path / "x.png"), "--size", "big"])
    assert "--size must be WIDTHxHEIGHT" in capsys.readouterr().err


# -- each scenario table: an unknown key and a bad value, named with the file ------------------------

PAPER = Path(__file__).resolve().parents[2] / "core" / "scenarios"


def _scenario(tmp_path: Path, extra: str, base: str = "otter_circle") -> Path:
    path = tmp_path / "s.toml"
    text = (PAPER / f"{base}.toml").read_text()
    path.write_text(_merge(text, extra))
    return path


def _merge(text: str, extra: str) -> str:
    """``extra``'s lines put into their tables of ``text`` (a new table is appended)."""
    lines = text.splitlines()
    table = None
    for raw in textwrap.dedent(extra).strip().splitlines():
        if raw.startswith("["):
            table = raw.strip()
            continue
        key = raw.split("=", 1)[0].strip()
        if table is None:
            start = 0
            end = next((i for i, line in enumerate(lines) if line.startswith("[")), len(lines))
        elif table in lines:
            start = lines.index(table) + 1
            end = next(
                (i for i in range(start, len(lines)) if lines[i].startswith("[")), len(lines)
            )
        else:
            lines += ["", table, raw]
            continue
        for i in range(start, end):
            if re.match(rf"{re.escape(key)}\s*=", lines[i]):
                lines[i] = raw
                break
        else:
            lines.insert(end, raw)
    return "\n".join(lines) + "\n"


TABLE_CASES = [
    ("bogus_key = 1", "unknown field 'bogus_key' (known: autopilot, "),
    ("t_final_s = -5.0", "t_final_s must be in (0, 1e+06], got -5.0"),
    ("steady_after_s = -1.0", "steady_after_s must be >= 0, got -1.0"),
    ("control_rate_hz = 1000.0", "control_rate_hz must be in [1, 200]"),
    ('[vessel]\nmodel = "nosuch"', "[vessel].model 'nosuch': unknown vessel 'nosuch'"),
    ('[vessel]\nfile = "x.toml"', "unknown field [vessel].file (known: model)"),
    ("[environment]\nbogus_key = 1", "bogus_key"),
    ("[environment.current]\nmean_speed_mps = -0.2", "mean_speed_mps"),
    ('[environment.wind]\nspeed_mps = "fast"', "speed_mps"),
    ("[trajectory]\nspeed_mps = -1.2", "[trajectory].speed_mps must be > 0 m/s, got -1.2"),
    ("[trajectory]\nradius_m = 0.0", "[trajectory].radius_m must be > 0 m, got 0.0"),
    ("[trajectory]\nclockwise = 1", "[trajectory].clockwise must be true or false, got 1"),
    ('[initial_state]\nu_mps = "x"', "u_mps"),
    ("[initial_state]\nbogus_key = 1", "bogus_key"),
    ('[controller]\ntype = "nope"', "nope"),
    ("[controller.los_pid]\nbogus_key = 1", "bogus_key"),
    ("[controller.asmc]\nlam = -4.5", "lam"),
    ("[sensors]\nnav_rate_hz = 0.0", "nav_rate_hz"),
    ("[sensors]\nbogus_key = 1", "bogus_key"),
    ("[sitl]\nesc_timeout_s = -1.0", "esc_timeout_s"),
    ('[autopilot]\nstart_mode = "LOITER"', "start_mode"),
    ("[autopilot]\nbogus_key = 1", "bogus_key"),
    ("[autopilot.design]\ndisturbance_u_N = -1.0", "disturbance_u_N"),
    ("[autopilot.model_error]\nbogus_key = 1", "bogus_key"),
]


@pytest.mark.parametrize(
    "extra, says", TABLE_CASES, ids=[e.split("\n")[-1] for e, _ in TABLE_CASES]
)
def test_every_scenario_table_names_the_file_and_the_key(extra, says, tmp_path, capsys):
    path = _scenario(tmp_path, extra)
    assert usv(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    line = _one_line_error(capsys, "usv run")
    assert str(path) in line and says in line, line
    assert not (tmp_path / "out").exists()  # nothing started


def test_the_trajectory_speed_is_refused_through_the_sweep_too(capsys):
    assert usv(["sweep", "otter_survey", "--set", "trajectory.speed_mps=-1.2", "--tf", "1"]) == 2
    assert (
        "scenario otter_survey: [trajectory].speed_mps must be > 0 m/s, got -1.2"
        in _one_line_error(capsys, "usv sweep")
    )


# -- each inbound MAVLink message: a bad one and its answer ------------------------------------------

NAN = math.nan


def _bad_messages(g):
    """One bad message per registered inbound message (``autopilot/gcs/router.py``) and what
    answers it: (message, reply type, field, value) or (message, None, text in the STATUSTEXT)."""
    A = m2
    return {
        "PARAM_REQUEST_LIST": (
            g.param_request_list_encode(7, 1),
            "",
            None,
            None,
        ),  # for system 7: not ours
        "PARAM_REQUEST_READ": (
            g.param_request_read_encode(1, 1, b"NO_SUCH_PARAM", -1),
            None,
            "unknown parameter 'NO_SUCH_PARAM'",
        ),
        "PARAM_SET": (
            g.param_set_encode(1, 1, b"FS_GCS_TIMEOUT", -5.0, 9),
            "PARAM_VALUE",
            "param_value",
            5.0,
        ),
        "MISSION_REQUEST_LIST": (
            g.mission_request_list_encode(1, 1, 9),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_UNSUPPORTED,
        ),
        "MISSION_REQUEST_INT": (
            g.mission_request_int_encode(1, 1, 5, 0),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_INVALID_SEQUENCE,
        ),
        "MISSION_REQUEST": (
            g.mission_request_encode(1, 1, 5, 0),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_INVALID_SEQUENCE,
        ),
        "MISSION_ACK": (
            g.mission_ack_encode(1, 1, A.MAV_MISSION_ERROR, 0),
            "",
            None,
            None,
        ),  # nothing to cancel: silence
        "MISSION_REQUEST_PARTIAL_LIST": (
            g.mission_request_partial_list_encode(1, 1, 5, 3, 0),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_UNSUPPORTED,
        ),
        "MISSION_COUNT": (
            g.mission_count_encode(1, 1, 65535, 0),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_NO_SPACE,
        ),
        "MISSION_ITEM_INT": (
            g.mission_item_int_encode(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0),
            "",
            None,
            None,
        ),
        "MISSION_ITEM": (
            g.mission_item_encode(1, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, NAN, 0, 0, 0),
            "",
            None,
            None,
        ),
        "MISSION_CLEAR_ALL": (
            g.mission_clear_all_encode(1, 1, 7),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_UNSUPPORTED,
        ),
        "MISSION_SET_CURRENT": (
            g.mission_set_current_encode(1, 1, 77),
            None,
            "seq 77 not in mission",
        ),
        "MISSION_WRITE_PARTIAL_LIST": (
            g.mission_write_partial_list_encode(1, 1, 0, 3, 0),
            "MISSION_ACK",
            "type",
            A.MAV_MISSION_UNSUPPORTED,
        ),
        "HEARTBEAT": (
            g.heartbeat_encode(200, 200, 0, 0, 0),
            "",
            None,
            None,
        ),  # not a GCS: nothing changes
        "COMMAND_LONG": (
            g.command_long_encode(1, 1, A.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 33, NAN, 0, 0, 0, 0, 0),
            "COMMAND_ACK",
            "result",
            A.MAV_RESULT_DENIED,
        ),
        "COMMAND_INT": (
            g.command_int_encode(
                1, 1, 6, A.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, NAN, 0, 0, 0, 0, 0, 0
            ),
            "COMMAND_ACK",
            "result",
            A.MAV_RESULT_DENIED,
        ),
        "SET_MODE": (g.set_mode_encode(1, 1, 99), "COMMAND_ACK", "result", A.MAV_RESULT_DENIED),
        "MANUAL_CONTROL": (
            g.manual_control_encode(1, 32767, -32768, 0, 32767, 0),
            "",
            None,
            None,
        ),  # clipped to [-1, 1]
        "RC_CHANNELS_OVERRIDE": (
            g.rc_channels_override_encode(1, 1, 65535, 0, 3000, 1, 0, 0, 0, 0),
            "",
            None,
            None,
        ),
        "SET_POSITION_TARGET_LOCAL_NED": (
            g.set_position_target_local_ned_encode(
                0, 1, 1, 1, 0, NAN, NAN, 0, 0, 0, 0, 0, 0, 0, 0, 0
            ),
            None,
            "Target ignored",
        ),
        "SET_POSITION_TARGET_GLOBAL_INT": (
            g.set_position_target_global_int_encode(
                0, 1, 1, 6, 0, 2**31 - 1, 2**31 - 1, 0, 0, 0, 0, 0, 0, 0, 0, 0
            ),
            None,
            "lat/lon out of range",
        ),
        "SETUP_SIGNING": None,  # the runner's (it holds the link's key): tests/autopilot/gcs/test_signing.py
        # MAVLink FTP: an unknown opcode (200) is NAKed (opcode 129, error 7 UnknownCommand)
        "FILE_TRANSFER_PROTOCOL": (g.file_transfer_protocol_encode(0, 1, 1, bytes([1, 0, 0, 200]) + bytes(247)),
                                   "FILE_TRANSFER_PROTOCOL", "payload", None),
    }


def test_every_inbound_mavlink_message_has_a_bad_case_and_its_answer():
    from autopilot.gcs.router import INBOUND
    from autopilot.gcs.station import GroundStation
    from autopilot.gcs.telemetry import VehicleState
    from autopilot.gcs.vehicle import VehicleContext
    from autopilot.params.apply import build_param_table
    from core.geodesy import Home

    g = encoder(GCS)
    cases = _bad_messages(g)
    assert set(cases) == set(INBOUND.messages()), "a new inbound message needs its bad case here"
    for name, case in cases.items():
        if case is None:
            continue
        station = GroundStation(
            encoder(VEHICLE), Home(63.43, 10.39, 0.0), build_param_table(), initial_mode="GUIDED"
        )
        ctx = VehicleContext(nav_fresh=True, escs_reporting=True, x_m=0.0, y_m=0.0, psi_rad=0.0)
        msg = carry(case[0], g, encoder(VEHICLE))
        out = [
            carry(m, encoder(VEHICLE), encoder(GCS))
            for m in station.handle(msg, 1.0, ctx, VehicleState())
        ]
        kinds = [m.get_type() for m in out]
        assert station.vehicle.mode == "GUIDED" and not station.vehicle.armed, (
            name
        )  # nothing changed
        if case[1] is None:  # refused with a STATUSTEXT naming why
            texts = " ".join(m.text for m in out if m.get_type() == "STATUSTEXT")
            assert case[2] in texts, (name, texts)
        elif case[1] == "":
            assert [k for k in kinds if k not in ("STATUSTEXT",)] == [], (name, kinds)
        else:
            reply = next(m for m in out if m.get_type() == case[1])
            if case[2] == "payload":                          # an FTP reply: NAK, unknown command
                payload = bytes(reply.payload)
                assert payload[3] == 129 and payload[5] == 200 and payload[12] == 7, (name, payload[:14])
            elif case[2] is not None:
                assert getattr(reply, case[2]) == case[3], (name, reply)
