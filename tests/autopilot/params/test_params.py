"""The parameter service: specs, the table, the MAVLink protocol over a real wire round
trip (pymavlink encoder -> bytes -> fresh parser), and .parm files."""

import math
import os
import struct

import pytest
from pymavlink import mavparm
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.params.encoding import ParamType, decode_param_id, format_value, to_float32
from autopilot.params.files import LoadReport, format_param_file, load_params, save_params
from autopilot.params.service import ParamService, ParamServiceConfig
from autopilot.params.spec import ParamSpec
from autopilot.params.table import ParamTable
from mavlink_wire import GCS, VEHICLE, encoder, wire



def specs():
    return [
        ParamSpec("ASMC_LAMBDA", 4.5, 0.1, 20.0, "m/s", "sliding-surface gain lambda",
                  reset="adaptive estimates"),
        ParamSpec("ASMC_EPS2", 1e-4, 1e-7, 1.0, "", "boundary-layer width eps2"),
        ParamSpec("NAV_TIMEOUT", 0.5, 0.05, 5.0, "s", "navigation age that trips the failsafe"),
        ParamSpec("CTRL_TYPE", 0, 0, 3, "", "controller: 0 asmc, 1 asmc_corrected, 2 smc, 3 los_pid",
                  ParamType.INT32, reset="controller state"),
        ParamSpec("FS_ACTION", 1, 0, 1, "", "failsafe: 0 report only, 1 zero thrust",
                  ParamType.INT32),
        ParamSpec("ASMC_ADAPT_GAMMA", 0.05, 0.0, 10.0, "", "adaptation gain (16-char id)"),
    ]


def table():
    return ParamTable(specs())


def service(t=None, **cfg):
    t = t if t is not None else table()
    return ParamService(t, encoder(VEHICLE),
                        ParamServiceConfig(**cfg))


def gcs_encoder():
    return encoder(GCS)


def request(build):
    """A GCS request built by ``build(encoder)``, as the vehicle receives it off the wire."""
    (msg,) = wire([build(gcs_encoder())], src=GCS)
    return msg


def values_on_wire(msgs):
    got = wire(msgs)
    assert all(m.get_type() == "PARAM_VALUE" for m in got)
    assert all((m.get_srcSystem(), m.get_srcComponent()) == VEHICLE for m in got)
    return got


# -- specs -----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, words", [
    (dict(name="ASMC_LAMBDA_TOO_LONG"), "longer than 16"),
    (dict(name="asmc_lambda"), "A-Z"),
    (dict(name=""), "non-empty"),
    (dict(default=25.0), "default 25.0 outside"),
    (dict(min=5.0, max=1.0, default=3.0), "min 5.0 > max 1.0"),
    (dict(default=math.nan), "finite"),
    (dict(max=math.inf), "finite"),
    (dict(default="4.5"), "must be a number"),
    (dict(type=42), "type 42"),
    (dict(type=ParamType.INT32, default=1.5, min=0, max=3), "must be an integer"),
    (dict(type=ParamType.INT32, default=0, min=0, max=2 ** 25), "range"),
    (dict(type=ParamType.UINT8, default=0, min=-1, max=3), "UINT8 range"),
    (dict(description=" "), "description"),
    (dict(unit=None), "unit must be a string"),
])
def test_spec_validation_names_the_problem(kwargs, words):
    base = dict(name="ASMC_LAMBDA", default=4.5, min=0.1, max=20.0, unit="m/s",
                description="gain")
    base.update(kwargs)
    with pytest.raises(ValueError, match=words):
        ParamSpec(**base)


def test_spec_normalises_types():
    s = ParamSpec("FS_ACTION", True, False, 1.0, "", "bool", 6)
    assert s.type is ParamType.INT32 and s.is_integer
    assert (s.default, s.min, s.max) == (1, 0, 1) and type(s.default) is int
    f = ParamSpec("X", 1, 0, 2, "m", "real")
    assert type(f.default) is float and not f.is_integer


def test_table_rejects_duplicates_and_non_specs():
    with pytest.raises(ValueError, match="twice"):
        ParamTable(specs() + [specs()[0]])
    with pytest.raises(TypeError):
        ParamTable(["ASMC_LAMBDA"])


# -- table -----------------------------------------------------------------------------

def test_table_lookups_and_defaults():
    t = table()
    assert len(t) == 6 and list(t)[0] == "ASMC_LAMBDA"
    assert t.get("ASMC_LAMBDA") == 4.5 and t.get("CTRL_TYPE") == 0
    assert t.get("ASMC_EPS2") == to_float32(1e-4)          # REAL32 held as float32
    assert t.index_of("CTRL_TYPE") == 3 and t.index_of("NOPE") is None and t.index_of(3) is None
    assert t.by_index(3).name == "CTRL_TYPE"
    assert t.by_index(6) is None and t.by_index(-1) is None and t.by_index(True) is None
    with pytest.raises(KeyError, match="NOPE"):
        t.get("NOPE")
    snap = t.snapshot()
    with pytest.raises(TypeError):
        snap["ASMC_LAMBDA"] = 1.0
    t.set("ASMC_LAMBDA", 5.0)
    assert snap["ASMC_LAMBDA"] == 4.5                      # a snapshot is a copy


def test_set_accepts_and_refuses_with_value_in_force():
    t = table()
    r = t.set("ASMC_LAMBDA", 7.25)
    assert r.ok and r.value_in_force == 7.25 and r.reason == "" and t.get("ASMC_LAMBDA") == 7.25
    for bad, words in [(20.5, "not in [0.1, 20.0] m/s"), (0.05, "not in"), (math.nan, "finite"),
                       (math.inf, "finite"), (-math.inf, "finite"), (1e39, "not in"),
                       ("8", "must be a number"), (None, "must be a number")]:
        r = t.set("ASMC_LAMBDA", bad)
        assert not r.ok and words in r.reason and "ASMC_LAMBDA" in r.reason, (bad, r)
        assert r.value_in_force == 7.25 and t.get("ASMC_LAMBDA") == 7.25
    r = t.set("NOPE", 1.0)
    assert not r.ok and r.value_in_force is None and "unknown parameter 'NOPE'" in r.reason
    r = t.set("CTRL_TYPE", 1.5)
    assert not r.ok and "not an integer" in r.reason and t.get("CTRL_TYPE") == 0
    r = t.set("CTRL_TYPE", 4)
    assert not r.ok and "CTRL_TYPE: 4 not in [0, 3]" == r.reason
    r = t.set("CTRL_TYPE", 2.0)
    assert r.ok and r.value_in_force == 2 and type(t.get("CTRL_TYPE")) is int
    assert t.set("FS_ACTION", False).value_in_force == 0


def test_float32_bounds_are_inside():
    t = table()
    lo = struct.unpack("<f", struct.pack("<f", 0.1))[0]    # what a GCS sends for 0.1
    assert lo > 0.1
    assert t.set("ASMC_LAMBDA", lo).ok and t.set("ASMC_LAMBDA", 0.1).ok
    assert t.get("ASMC_LAMBDA") == lo


def test_pending_changes_drain_at_step_boundary():
    t = table()
    assert t.pending_changes() == ()
    t.set("ASMC_LAMBDA", 5.0)
    t.set("CTRL_TYPE", 1)
    t.set("ASMC_LAMBDA", 6.0)                              # coalesces, keeps the first old
    t.set("NAV_TIMEOUT", 99.0)                             # refused: no change
    t.set("FS_ACTION", 0)
    t.set("FS_ACTION", 1)                                  # back: no change
    t.set("ASMC_EPS2", t.get("ASMC_EPS2"))                 # same value: no change
    ch = t.pending_changes()
    assert [(c.name, c.old, c.new) for c in ch] == [("ASMC_LAMBDA", 4.5, 6.0), ("CTRL_TYPE", 0, 1)]
    assert ch[0].reset == "adaptive estimates" and ch[1].reset == "controller state"
    assert t.pending_changes() == ()                       # drained


# -- protocol --------------------------------------------------------------------------

def test_list_streams_every_value_paced_across_polls():
    svc = service(stream_rate_per_s=100.0, stream_burst_max=2)
    r = svc.handle(request(lambda g: g.param_request_list_encode(1, 1)))
    assert r.handled and r.messages == () and svc.streaming
    sent = []
    counts = []
    for now_s in (0.0, 0.0, 0.01, 0.015, 0.05, 1.0, 2.0):
        out = svc.poll(now_s)
        counts.append(len(out))
        sent += out
    assert counts == [2, 0, 1, 0, 2, 1, 0]                 # burst 2, then 100/s, capped
    got = values_on_wire(sent)
    t = svc.table
    assert [m.param_index for m in got] == list(range(6))
    assert all(m.param_count == 6 for m in got)
    assert [m.param_id for m in got] == list(t)
    for m in got:
        spec = t.spec(m.param_id)
        assert m.param_type == spec.type
        assert m.param_value == pytest.approx(t.get(m.param_id), rel=1e-7)
    assert not svc.streaming and svc.poll(3.0) == []


def test_list_at_50hz_never_blocks_and_sends_each_once():
    big = ParamTable([ParamSpec(f"P{i:03d}", float(i), 0.0, 1000.0, "", "x") for i in range(300)])
    svc = service(big)                                     # 200/s, burst 10
    svc.handle(request(lambda g: g.param_request_list_encode(1, 0)))
    sent, per_poll = [], []
    for k in range(200):
        out = svc.poll(k * 0.02)
        per_poll.append(len(out))
        sent += out
        if not svc.streaming:
            break
    assert max(per_poll) <= 10 and max(per_poll[1:]) <= 4  # 200/s at 50 Hz: 4 a poll
    assert len(per_poll) == pytest.approx(1 + (300 - 10) / 4, abs=1)  # about 1.5 s
    got = values_on_wire(sent)
    assert [m.param_index for m in got] == list(range(300))
    assert {m.param_count for m in got} == {300}


def test_new_list_request_restarts_stream():
    svc = service(stream_burst_max=3)
    req = request(lambda g: g.param_request_list_encode(1, 1))
    svc.handle(req)
    first = svc.poll(0.0)
    svc.handle(req)
    second = svc.poll(1.0)
    assert [m.param_index for m in values_on_wire(first)] == [0, 1, 2]
    assert [m.param_index for m in values_on_wire(second)] == [0, 1, 2]
    assert svc.stream_remaining == 3


def test_poll_tolerates_bad_time():
    svc = service(stream_burst_max=2, stream_rate_per_s=10.0)
    svc.handle(request(lambda g: g.param_request_list_encode(1, 1)))
    assert len(svc.poll(5.0)) == 2
    assert svc.poll(math.nan) == [] and svc.poll(1.0) == [] and svc.poll("x") == []
    assert len(svc.poll(5.1)) == 1                         # from the last good time


def test_read_by_id_and_by_index():
    svc = service()
    r = svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"NAV_TIMEOUT", -1)))
    (m,) = values_on_wire(r.messages)
    assert (m.param_id, m.param_index, m.param_count) == ("NAV_TIMEOUT", 2, 6)
    assert m.param_value == pytest.approx(0.5) and m.param_type == mavlink2.MAV_PARAM_TYPE_REAL32
    # by index: the id is ignored
    r = svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"NAV_TIMEOUT", 3)))
    (m,) = values_on_wire(r.messages)
    assert (m.param_id, m.param_index) == ("CTRL_TYPE", 3)
    assert m.param_type == mavlink2.MAV_PARAM_TYPE_INT32 and m.param_value == 0.0


def test_read_unknown_sends_nothing_but_a_notice():
    svc = service()
    r = svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"NO_SUCH", -1)))
    assert r.handled and r.messages == () and "unknown parameter 'NO_SUCH'" in r.notice
    r = svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"", 6)))
    assert r.handled and r.messages == () and "index 6" in r.notice
    assert svc.stats["reads_unknown"] == 2


def test_set_accepted_and_refused_replies_carry_value_in_force():
    svc = service()

    def set_(name, value, ptype=mavlink2.MAV_PARAM_TYPE_REAL32):
        return svc.handle(request(lambda g: g.param_set_encode(1, 1, name, value, ptype)))

    r = set_(b"ASMC_LAMBDA", 6.5)
    (m,) = values_on_wire(r.messages)
    assert r.set_result.ok and r.notice == ""
    assert (m.param_id, m.param_value, m.param_index, m.param_count) == ("ASMC_LAMBDA", 6.5, 0, 6)
    for bad in (25.0, math.nan, math.inf, -math.inf):
        r = set_(b"ASMC_LAMBDA", bad)
        (m,) = values_on_wire(r.messages)
        assert not r.set_result.ok and "ASMC_LAMBDA" in r.notice
        assert m.param_value == 6.5                        # the value still in force
    assert len(r.notice) <= 50                             # fits a STATUSTEXT
    r = set_(b"NO_SUCH", 1.0)
    assert r.handled and r.messages == () and "unknown parameter" in r.notice
    assert svc.table.get("ASMC_LAMBDA") == 6.5
    assert svc.stats["sets_accepted"] == 1 and svc.stats["sets_refused"] == 4
    assert [c.name for c in svc.table.pending_changes()] == ["ASMC_LAMBDA"]


def test_int_params_are_c_cast_both_ways():
    svc = service()
    # MAVProxy / ArduPilot style: the float's value is the integer, param_type ignored
    r = svc.handle(request(lambda g: g.param_set_encode(1, 1, b"CTRL_TYPE", 2.0,
                                                         mavlink2.MAV_PARAM_TYPE_REAL32)))
    (m,) = values_on_wire(r.messages)
    assert r.set_result.ok and m.param_value == 2.0 and m.param_type == mavlink2.MAV_PARAM_TYPE_INT32
    assert svc.table.get("CTRL_TYPE") == 2
    # a byte-wise (PX4 style) 3 is a denormal float: refused, not rounded to 0
    bytewise3 = struct.unpack("<f", struct.pack("<i", 3))[0]
    r = svc.handle(request(lambda g: g.param_set_encode(1, 1, b"CTRL_TYPE", bytewise3,
                                                         mavlink2.MAV_PARAM_TYPE_INT32)))
    (m,) = values_on_wire(r.messages)
    assert not r.set_result.ok and "not an integer" in r.notice and m.param_value == 2.0


@pytest.mark.parametrize("target, ours", [
    ((1, 1), True), ((0, 1), True), ((1, 0), True), ((0, 0), True),
    ((2, 1), False), ((1, 2), False), ((2, 0), False),
])
def test_target_filtering(target, ours):
    svc = service()
    for build in (lambda g: g.param_request_list_encode(*target),
                  lambda g: g.param_request_read_encode(*target, b"ASMC_LAMBDA", -1),
                  lambda g: g.param_set_encode(*target, b"ASMC_LAMBDA", 3.0, 9)):
        r = svc.handle(request(build))
        assert r.handled is ours
        if not ours:
            assert r.messages == () and r.notice == ""
    assert svc.table.get("ASMC_LAMBDA") == (3.0 if ours else 4.5)
    assert svc.streaming is ours


def test_other_messages_are_not_ours():
    svc = service()
    hb = request(lambda g: g.heartbeat_encode(6, 8, 0, 0, 0))
    assert not svc.handle(hb).handled
    assert not svc.handle(object()).handled and not svc.handle(None).handled


def test_sixteen_char_ids_without_nul():
    svc = service()
    name = b"ASMC_ADAPT_GAMMA"
    assert len(name) == 16
    req = request(lambda g: g.param_request_read_encode(1, 1, name, -1))
    assert req.param_id == "ASMC_ADAPT_GAMMA"
    (m,) = values_on_wire(svc.handle(req).messages)
    assert m.param_id == "ASMC_ADAPT_GAMMA" and m.param_index == 5
    r = svc.handle(request(lambda g: g.param_set_encode(1, 1, name, 0.25, 9)))
    (m,) = values_on_wire(r.messages)
    assert r.set_result.ok and m.param_id == "ASMC_ADAPT_GAMMA" and m.param_value == 0.25
    assert decode_param_id(b"ASMC_ADAPT_GAMMA") == "ASMC_ADAPT_GAMMA"
    assert decode_param_id(b"CTRL_TYPE\x00\x00\x00\x00\x00\x00\x00") == "CTRL_TYPE"
    assert decode_param_id("CTRL_TYPE\x00junk") == "CTRL_TYPE"
    assert decode_param_id(b"\xff\xfe") is None and decode_param_id(7) is None


def test_empty_table_ignores_list():
    svc = service(ParamTable([]))
    assert svc.handle(request(lambda g: g.param_request_list_encode(1, 1))).handled
    assert not svc.streaming and svc.poll(1.0) == []


def test_config_validation():
    for kwargs in (dict(system_id=0), dict(component_id=256), dict(stream_rate_per_s=0.0),
                   dict(stream_rate_per_s=math.inf), dict(stream_burst_max=0)):
        with pytest.raises(ValueError):
            ParamServiceConfig(**kwargs)
    with pytest.raises(TypeError):
        ParamService(table(), object())


# -- files -----------------------------------------------------------------------------

def test_save_load_round_trip(tmp_path):
    t = table()
    for name, value in [("ASMC_LAMBDA", 7.3), ("ASMC_EPS2", 1.5e-7), ("CTRL_TYPE", 3),
                        ("FS_ACTION", 0), ("NAV_TIMEOUT", 0.1)]:
        assert t.set(name, value).ok
    path = tmp_path / "usv.parm"
    rep = save_params(path, t)
    assert rep.ok and rep.count == 6 and rep.error == ""
    text = path.read_text()
    lines = text.splitlines()
    assert [ln.split()[0] for ln in lines] == sorted(t)
    assert "CTRL_TYPE        3" in lines and "FS_ACTION        0" in lines  # %-16.16s, no decimals
    assert "ASMC_ADAPT_GAMMA 0.05" in lines and "ASMC_EPS2        1.5e-07" in lines
    fresh = table()
    rep = load_params(path, fresh)
    assert rep.ok and rep.file_found and set(rep.applied) == set(t)
    assert dict(fresh.snapshot()) == dict(t.snapshot())
    assert os.listdir(tmp_path) == ["usv.parm"]            # no temporary file left


def test_mavproxy_reads_ours_and_we_read_mavproxys(tmp_path, capsys):
    t = table()
    t.set("ASMC_LAMBDA", 9.75)
    t.set("CTRL_TYPE", 2)
    ours = tmp_path / "ours.parm"
    assert save_params(ours, t).ok
    mp = mavparm.MAVParmDict()
    assert mp.load(str(ours))                              # MAVProxy's own reader
    assert mp["ASMC_LAMBDA"] == 9.75 and mp["CTRL_TYPE"] == 2.0 and len(mp) == 6
    theirs = tmp_path / "theirs.parm"
    mp.save(str(theirs))                                   # MAVProxy's own writer (%f)
    fresh = table()
    rep = load_params(theirs, fresh)
    assert rep.ok and len(rep.applied) == 6
    assert dict(fresh.snapshot()) == pytest.approx(dict(t.snapshot()), rel=1e-6, abs=1e-6)


def test_hand_written_file_with_comments_and_odd_spacing(tmp_path):
    path = tmp_path / "hand.parm"
    path.write_text("# tuned on the lake, 2024-05-01\n"
                    "\n"
                    "ASMC_LAMBDA\t\t 5.5   # was 4.5\n"
                    "   NAV_TIMEOUT    0.8\n"
                    "CTRL_TYPE,1\n"
                    "FS_ACTION 0x0\r\n"
                    "ASMC_EPS2 2e-3\n"
                    "    # indented comment\n")
    t = table()
    rep = load_params(path, t)
    assert rep.ok, rep
    assert rep.applied == ("ASMC_LAMBDA", "NAV_TIMEOUT", "CTRL_TYPE", "FS_ACTION", "ASMC_EPS2")
    assert (t.get("ASMC_LAMBDA"), t.get("CTRL_TYPE"), t.get("FS_ACTION")) == (5.5, 1, 0)
    assert t.get("NAV_TIMEOUT") == to_float32(0.8) and t.get("ASMC_EPS2") == to_float32(2e-3)
    assert "5 applied" in rep.summary()


def test_unknown_and_refused_are_reported_not_applied(tmp_path):
    path = tmp_path / "mixed.parm"
    path.write_text("ASMC_LAMBDA 6\nOLD_PARAM 1\nNAV_TIMEOUT 50\nCTRL_TYPE 1.5\nASMC_EPS2 nan\n")
    t = table()
    rep = load_params(path, t)
    assert not rep.ok and rep.applied == ("ASMC_LAMBDA",) and rep.unknown == ("OLD_PARAM",)
    assert [n for n, _ in rep.refused] == ["NAV_TIMEOUT", "CTRL_TYPE", "ASMC_EPS2"]
    assert t.get("NAV_TIMEOUT") == 0.5 and t.get("CTRL_TYPE") == 0 and t.get("ASMC_LAMBDA") == 6.0
    assert "1 unknown (OLD_PARAM)" in rep.summary() and "3 refused" in rep.summary()


@pytest.mark.parametrize("content, words", [
    (bytes(range(256)) * 4, "not a text file"),
    (b"ASMC_LAMBDA 5\x00\x00\x00", "NUL"),
    (b"ASMC_LAMBDA 5.5\nNAV_TIMEOUT\n", "line 2: expected 'NAME VALUE'"),
    (b"ASMC_LAMBDA 5.5\nCTRL_TYPE notanumber\n", "line 2: CTRL_TYPE value 'notanumber' is not a number"),
    (b"ASMC_LAMBDA 5.5 extra\n", "line 1"),
    (b"FS_ACTION 0xZZ\n", "not a number"),
])
def test_corrupt_file_keeps_defaults(tmp_path, content, words):
    path = tmp_path / "bad.parm"
    path.write_bytes(content)
    t = table()
    rep = load_params(path, t)
    assert rep.file_found and not rep.ok and rep.applied == ()
    assert any(words in e for e in rep.errors), rep.errors
    assert "not loaded" in rep.summary() and "table unchanged" in rep.summary()
    assert dict(t.snapshot()) == dict(table().snapshot()) and t.pending_changes() == ()


def test_missing_and_unreadable_files(tmp_path):
    t = table()
    rep = load_params(tmp_path / "none.parm", t)
    assert rep == LoadReport(str(tmp_path / "none.parm"), False) and rep.ok
    assert "defaults in force" in rep.summary()
    rep = load_params(tmp_path, t)                         # a directory
    assert rep.file_found and not rep.ok and "cannot read" in rep.errors[0]
    big = tmp_path / "big.parm"
    big.write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    assert "larger than" in load_params(big, t).errors[0]
    assert dict(t.snapshot()) == dict(table().snapshot())


def test_atomic_save_keeps_old_file_when_replace_fails(tmp_path, monkeypatch):
    path = tmp_path / "usv.parm"
    t = table()
    assert save_params(path, t).ok
    before = path.read_bytes()

    def failing_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", failing_replace)
    t.set("ASMC_LAMBDA", 11.0)
    rep = save_params(path, t)
    assert not rep.ok and "No space left on device" in rep.error and str(path) in rep.error
    assert path.read_bytes() == before                     # old file intact
    assert os.listdir(tmp_path) == ["usv.parm"]            # temporary file removed
    monkeypatch.undo()
    assert save_params(path, t).ok and "ASMC_LAMBDA      11.0" in path.read_text()


def test_save_into_missing_directory_is_reported(tmp_path):
    rep = save_params(tmp_path / "no" / "such" / "usv.parm", table())
    assert not rep.ok and "No such file or directory" in rep.error


def test_format_value():
    assert format_value(3) == "3" and format_value(-2) == "-2"
    assert format_value(4.5) == "4.5" and format_value(20.0) == "20.0"
    assert format_value(to_float32(0.1)) == "0.1" and format_value(1e-7) == "1e-07"
    assert format_param_file(ParamTable([])) == ""


# -- boundaries, exact reports and counters (issue 12 item 7: the mutation run's survivors) --

def test_by_index_and_spec_at_their_bounds():
    t = table()
    assert t.by_index(0).name == "ASMC_LAMBDA" and t.by_index(5).name == "ASMC_ADAPT_GAMMA"
    assert t.by_index(6) is None and t.by_index(-1) is None
    assert t.spec("NO_SUCH") is None and t.spec(["ASMC_LAMBDA"]) is None and t.spec(None) is None


def test_read_at_index_zero_and_by_id_when_the_index_is_negative():
    svc = service()
    (m,) = values_on_wire(svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"CTRL_TYPE", 0))).messages)
    assert (m.param_id, m.param_index) == ("ASMC_LAMBDA", 0)               # index 0 wins over the id
    (m,) = values_on_wire(svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"CTRL_TYPE", -2))).messages)
    assert (m.param_id, m.param_index) == ("CTRL_TYPE", 3)                 # any negative index: by id
    assert svc.stats["reads"] == 2 and svc.stats["reads_unknown"] == 0


class _Msg:
    """A parameter request as a hand-rolled sender may leave it: only some fields."""

    def __init__(self, kind, **fields):
        self._kind = kind
        self.target_system, self.target_component = 1, 1
        self.__dict__.update(fields)

    def get_type(self):
        return self._kind


def test_a_read_or_set_without_the_fields_is_answered_with_a_notice():
    svc = service()
    r = svc.handle(_Msg("PARAM_REQUEST_READ", param_id=b"NAV_TIMEOUT"))       # no param_index: by id
    (m,) = values_on_wire(r.messages)
    assert m.param_id == "NAV_TIMEOUT"
    r = svc.handle(_Msg("PARAM_REQUEST_READ"))                                # neither field
    assert (r.handled, r.messages, r.notice) == (True, (), "unknown parameter (not text)")
    r = svc.handle(_Msg("PARAM_SET"))                                         # no id
    assert (r.handled, r.messages, r.notice) == (True, (), "unknown parameter (id not text)")
    assert (r.set_result.ok, r.set_result.reason) == (False, "unknown parameter (id not text)")
    assert svc.handle(_Msg("PARAM_SET", param_id=b"\xff")).notice == "unknown parameter (id not text)"
    r = svc.handle(_Msg("PARAM_SET", param_id=b"ASMC_LAMBDA"))                # no value: refused
    assert r.handled and not r.set_result.ok and r.messages
    assert svc.stats == {"list_requests": 0, "streamed": 0, "reads": 2, "reads_unknown": 1, "sets_accepted": 0,
                         "sets_refused": 1, "sets_unknown": 2, "not_ours": 0}


def test_service_counters_count_each_request_once():
    svc = service()
    for _ in range(2):
        svc.handle(request(lambda g: g.param_request_list_encode(1, 1)))
        svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"NAV_TIMEOUT", -1)))
        svc.handle(request(lambda g: g.param_request_read_encode(1, 1, b"NO_SUCH", -1)))
        r = svc.handle(request(lambda g: g.param_set_encode(1, 1, b"NO_SUCH", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32)))
        assert (r.handled, r.messages) == (True, ()) and r.set_result is not None and not r.set_result.ok
        assert r.notice == r.set_result.reason != ""
        r = svc.handle(request(lambda g: g.param_set_encode(1, 1, b"ASMC_LAMBDA", 99.0,
                                                            mavlink2.MAV_PARAM_TYPE_REAL32)))
        assert r.handled and len(r.messages) == 1 and not r.set_result.ok
        r = svc.handle(request(lambda g: g.param_set_encode(1, 1, b"ASMC_LAMBDA", 5.0,
                                                            mavlink2.MAV_PARAM_TYPE_REAL32)))
        assert r.handled and r.set_result.ok
    assert svc.stats == {"list_requests": 2, "streamed": 0, "reads": 4, "reads_unknown": 2, "sets_accepted": 2,
                         "sets_refused": 2, "sets_unknown": 2, "not_ours": 0}


def test_load_report_summaries_word_for_word():
    p = "/x/usv.parm"
    one = LoadReport(p, True, errors=("line 1: bad",))
    assert one.summary() == "parameter file /x/usv.parm not loaded (line 1: bad): table unchanged"
    two = LoadReport(p, True, errors=("line 1: bad", "line 2: bad"))
    assert two.summary() == "parameter file /x/usv.parm not loaded (line 1: bad; ...): table unchanged"
    many = LoadReport(p, True, applied=("A",), unknown=tuple("UVWXYZ"),
                      refused=tuple((n, f"{n} refused") for n in "PQRS"))
    assert many.summary() == ("parameter file /x/usv.parm: 1 applied, 6 unknown (U, V, W, X, Y), "
                              "4 refused (P refused; Q refused; R refused)")


def test_parse_errors_clip_long_lines_names_and_values_exactly():
    from autopilot.params.files import parse_param_file
    line40, line41 = "A B C " + "x" * 34, "A B C " + "x" * 35
    assert parse_param_file(line40)[1] == [f"line 1: expected 'NAME VALUE', got {line40!r}"]
    assert parse_param_file(line41)[1] == [f"line 1: expected 'NAME VALUE', got {line41[:40] + '...'!r}"]
    name, value = "N" * 21, "v" * 21
    assert parse_param_file(f"{name} {value}")[1] == [f"line 1: {'N' * 20} value {'v' * 20 + '...'!r} is not a number"]
    assert parse_param_file(f"N {'v' * 20}")[1] == [f"line 1: N value {'v' * 20!r} is not a number"]


def test_parse_reads_every_line_comments_and_hex():
    from autopilot.params.files import parse_param_file
    entries, errors = parse_param_file("# header\n\nA 1 # note # more\nB bad\nC 0x1F\nD 0X10\n")
    assert entries == [("A", 1.0), ("C", 31), ("D", 16)]
    assert errors == ["line 4: B value 'bad' is not a number"]


def test_load_reports_name_the_file_and_the_size_limit_is_inclusive(tmp_path):
    from autopilot.params.files import MAX_FILE_BYTES
    t = table()
    exact = tmp_path / "exact.parm"
    exact.write_bytes(b"ASMC_LAMBDA 6\n" + b"#" * (MAX_FILE_BYTES - 15) + b"\n")
    assert exact.stat().st_size == MAX_FILE_BYTES
    rep = load_params(exact, t)
    assert rep.ok and rep.path == str(exact) and rep.applied == ("ASMC_LAMBDA",)
    over = tmp_path / "over.parm"
    over.write_bytes(exact.read_bytes() + b"\n")
    rep = load_params(over, t)
    assert (rep.path, rep.file_found, rep.errors) == (str(over), True, (
        f"larger than {MAX_FILE_BYTES} bytes: not a parameter file",))
    rep = load_params(tmp_path, t)
    assert (rep.path, rep.errors) == (str(tmp_path), (f"cannot read {tmp_path}: Is a directory",))
    for content, error in ((b"A 1\n\xff\n", "not a text file (byte 0xff at offset 4 is not UTF-8)"),
                           (b"A 1\x00\x00 2\n", "not a text file (NUL byte at offset 3)"),
                           (b"A\n", "line 1: expected 'NAME VALUE', got 'A'")):
        bad = tmp_path / "bad.parm"
        bad.write_bytes(content)
        assert load_params(bad, t) == LoadReport(str(bad), True, errors=(error,))
    ok = tmp_path / "ok.parm"
    ok.write_text("OLD 1\nASMC_LAMBDA 7\n")
    assert load_params(ok, t).path == str(ok)


def test_save_reports_and_file_modes(tmp_path):
    t = table()
    new = tmp_path / "new.parm"
    rep = save_params(new, t)
    assert rep == save_params(new, t) and (rep.ok, rep.path, rep.count, rep.error) == (True, str(new), 6, "")
    assert new.stat().st_mode & 0o7777 == 0o644                   # a new file: rw-r--r--
    os.chmod(new, 0o600)
    assert save_params(new, t).ok and new.stat().st_mode & 0o7777 == 0o600   # an existing file keeps its mode
    missing = tmp_path / "no" / "usv.parm"
    rep = save_params(missing, t)
    assert (rep.ok, rep.path, rep.count) == (False, str(missing), 0)
    assert rep.error == f"cannot save parameters to {missing}: No such file or directory"


def test_service_refuses_bad_construction_with_its_reason():
    with pytest.raises(TypeError, match=r"^ParamService needs a ParamTable, got dict$"):
        ParamService({}, encoder(VEHICLE))
    with pytest.raises(TypeError, match=r"^ParamService needs a MAVLink encoder with param_value_encode$"):
        ParamService(table(), object())
    with pytest.raises(TypeError, match=r"^ParamService config must be a ParamServiceConfig$"):
        ParamService(table(), encoder(VEHICLE), {"system_id": 1})
    with pytest.raises(ValueError, match=r"^param service: stream_burst_max must be"):
        ParamServiceConfig(stream_burst_max=0)


def test_requests_for_others_and_without_a_target_are_counted_not_ours():
    svc = service()
    other = request(lambda g: g.param_request_list_encode(2, 1))
    assert svc.handle(other) == svc.handle(other)
    no_component = _Msg("PARAM_REQUEST_LIST")
    del no_component.target_component
    assert not svc.handle(no_component).handled
    no_system = _Msg("PARAM_REQUEST_LIST")
    del no_system.target_system
    assert not svc.handle(no_system).handled
    assert svc.stats["not_ours"] == 4 and svc.stats["list_requests"] == 0


def test_the_list_stream_counts_what_it_streamed():
    svc = service(stream_rate_per_s=100.0, stream_burst_max=10)
    svc.handle(request(lambda g: g.param_request_list_encode(1, 1)))
    assert len(svc.poll(0.0)) == 6 and svc.stats["streamed"] == 6
    svc.handle(request(lambda g: g.param_request_list_encode(1, 1)))
    assert len(svc.poll(1.0)) == 6 and svc.stats["streamed"] == 12


def test_param_id_is_cut_at_the_first_nul():
    assert decode_param_id(b"NAV_TIMEOUT\x00XY\x00Z") == "NAV_TIMEOUT"
    assert decode_param_id(bytearray(b"A\x00B")) == "A"


def test_refusal_reasons_word_for_word():
    t = ParamTable([ParamSpec("A", 4.5, 0.1, 20.0, "m/s", "a"), ParamSpec("I", 0, 0, 3, "", "i", ParamType.INT32)])
    assert t.check(5, 1.0) == (None, "parameter name must be a string, got int")
    assert t.check("X" * 41, 1.0) == (None, f"unknown parameter {'X' * 40!r}")
    assert t.check("A", "7") == (None, "A: value must be a number, got str")
    # a real shows the value sent (not its float32), an integer the integer, a huge one as sent
    assert t.check("A", 20.000001) == (None, "A: 20.000001 not in [0.1, 20.0] m/s")
    assert t.check("I", 4.0) == (None, "I: 4 not in [0, 3]")
    assert t.check("I", 999_999_999.0) == (None, "I: 999999999 not in [0, 3]")
    assert t.check("I", 1e9) == (None, "I: 1000000000.0 not in [0, 3]")
    r = t.set("I", 4.0)
    assert (r.ok, r.value_in_force, r.reason) == (False, 0, "I: 4 not in [0, 3]") and r.ok is False


def test_param_id_bytes_are_cut_before_decoding_and_text_at_the_first_nul():
    assert decode_param_id(b"NAV_TIMEOUT\x00\xff\x00") == "NAV_TIMEOUT"   # garbage after the NUL
    assert decode_param_id(b"NAV TIMEOUT\x00") == "NAV TIMEOUT"
    assert decode_param_id("A\x00B\x00C") == "A"


def test_every_malformed_line_is_reported():
    from autopilot.params.files import parse_param_file
    entries, errors = parse_param_file("A\nB 1 2\nC x\nD 4\n")
    assert entries == [("D", 4.0)]
    assert errors == ["line 1: expected 'NAME VALUE', got 'A'", "line 2: expected 'NAME VALUE', got 'B 1 2'",
                      "line 3: C value 'x' is not a number"]


@pytest.mark.parametrize("old, enable, action", [(0, 1, 0), (1, 1, 2), (2, 1, 1)])
def test_an_old_file_with_fs_gcs_action_is_read_as_fs_gcs_enable_and_fs_action(tmp_path, old, enable, action):
    """FS_GCS_ACTION (0 continue, 1 HOLD, 2 RTL; always on) became ArduPilot's pair: the old
    meaning is kept (on, with the same action), the report says so and a save writes the new names."""
    from autopilot.params.apply import build_param_table
    path = tmp_path / "old.parm"
    path.write_text(f"FS_GCS_ACTION {old}\nLOS_K_ALONG 0.3\n")
    t = build_param_table()
    rep = load_params(path, t)
    assert rep.ok and rep.applied == ("FS_GCS_ENABLE", "FS_ACTION", "LOS_K_ALONG")
    assert rep.renamed == (("FS_GCS_ACTION", f"FS_GCS_ACTION {old} read as FS_GCS_ENABLE 1, FS_ACTION {action}"),)
    assert "renamed: FS_GCS_ACTION" in rep.summary()
    assert (t.get("FS_GCS_ENABLE"), t.get("FS_ACTION")) == (enable, action)
    assert save_params(path, t).ok
    text = path.read_text()
    assert "FS_GCS_ACTION" not in text and "FS_GCS_ENABLE" in text


def test_an_old_name_with_a_value_it_never_had_is_refused(tmp_path):
    from autopilot.params.apply import build_param_table
    path = tmp_path / "old.parm"
    path.write_text("FS_GCS_ACTION 5\n")
    t = build_param_table()
    rep = load_params(path, t)
    assert not rep.ok and rep.refused == (("FS_GCS_ACTION", "FS_GCS_ACTION 5 was not 0, 1 or 2"),)
    assert t.get("FS_GCS_ENABLE") == 0
