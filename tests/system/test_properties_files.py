"""Property tests (hypothesis) for the file parsers: mission files (QGC WPL 110, .plan),
parameter files, scenario TOML (with the per-process tables composed) and vessel files.

The contract checked: whatever the bytes, the parser returns a result or raises its own
error type with a non-empty message; no other exception escapes. Inputs are random
bytes/text and structured-but-wrong (mutated valid files, wrong types, NaN/inf, huge
numbers, out-of-range enums). Budgets are small (the suite runs on 2 shared cores).
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import drivers.mavlink_link  # noqa: F401  (sets MAVLINK20 before pymavlink is imported)
from autopilot.mavlink import mission_items as mi  # noqa: E402
from autopilot.gcs.mission_files import (MissionFileError, PlannedHome, load_mission, load_plan,  # noqa: E402
                                         load_wpl, save_plan, save_wpl)
from autopilot.mavlink.mission_items import MissionItem  # noqa: E402
from autopilot.params.apply import build_param_table  # noqa: E402
from autopilot.params.files import LoadReport, format_param_file, load_params, parse_param_file  # noqa: E402
from core.scenario import SCENARIO_DIR, ScenarioError, scenario_from_data  # noqa: E402
from core.vessel import VESSEL_DIR, VesselFileError, load_vessel, vessel_from_dict  # noqa: E402
from tools.compose import compose  # noqa: E402

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

_TMP = tempfile.TemporaryDirectory(prefix="usv-props-")


def _write(name: str, data: bytes | str) -> Path:
    path = Path(_TMP.name) / name
    if isinstance(data, str):
        path.write_text(data, encoding="utf-8", errors="surrogatepass")
    else:
        path.write_bytes(data)
    return path


def _own_error(exc: BaseException, cls: type) -> None:
    assert isinstance(exc, cls), f"{type(exc).__name__} escaped: {exc!r}"
    assert str(exc).strip(), "error without a message"


# values that break parsers: wrong types, NaN/inf, huge numbers, out-of-range enums
WEIRD = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-2**70, max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e300, 2**31, -2**31 - 1, 255, 256, -1]),
    st.text(max_size=8), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)
TOML_WEIRD = st.one_of(  # what TOML can hold (no None)
    st.booleans(), st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e300, 0, -1, 0.0, 1e-300]),
    st.text(max_size=8), st.lists(st.floats(allow_nan=False), max_size=4),
    st.dictionaries(st.text(min_size=1, max_size=6), st.integers(), max_size=2),
)


def _mutate_tokens(draw, text: str, sep: str) -> str:
    """Replace a few tokens of a valid text with weird ones (numbers, words, nothing)."""
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        parts = lines[i].split(sep)
        j = draw(st.integers(0, max(0, len(parts) - 1)))
        token = draw(st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e309", "99999999999999999999", "-1", "",
                                                "0x10", "1.5", "x", "65536", "2147483648"]),
                               st.text(max_size=6)))
        action = draw(st.sampled_from(["replace", "drop", "dup"]))
        if action == "replace" and parts:
            parts[j] = token
        elif action == "drop" and parts:
            del parts[j]
        else:
            parts.insert(j, token)
        lines[i] = sep.join(parts)
    if draw(st.booleans()):
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i] if draw(st.booleans()) else draw(st.text(max_size=20)))
    return "\n".join(lines)


# -- mission files ------------------------------------------------------------------------

HOME = PlannedHome(59.9138688, 10.7522454, 12.5)
ITEMS = [
    MissionItem(0, 6, mi.NAV_WAYPOINT, current=1, param2=3.0, x=59.9141234, y=10.7531987, z=0.0),
    MissionItem(1, 2, mi.DO_CHANGE_SPEED, param1=1.0, param2=2.5, param3=-1.0),
    MissionItem(2, 3, mi.NAV_LOITER_TURNS, param1=2.0, param3=-40.0, param4=math.nan, x=59.9152001, y=10.7549999, z=5.0),
    MissionItem(3, 2, mi.DO_JUMP, param1=2.0, param2=3.0),
    MissionItem(4, 2, mi.NAV_RETURN_TO_LAUNCH),
]
save_wpl(_write("valid.waypoints", ""), ITEMS, HOME)
VALID_WPL = (Path(_TMP.name) / "valid.waypoints").read_text()
save_plan(_write("valid.plan", ""), ITEMS, HOME)
VALID_PLAN = json.loads((Path(_TMP.name) / "valid.plan").read_text())


def _load_any(path: Path, *loaders):
    for load in loaders:
        try:
            load(path)
        except Exception as exc:  # noqa: BLE001 - the property under test
            _own_error(exc, MissionFileError)


def test_valid_mission_files_load():
    assert len(load_wpl(_write("v.waypoints", VALID_WPL)).items) == len(ITEMS)
    assert len(load_plan(_write("v.plan", json.dumps(VALID_PLAN))).items) == len(ITEMS)


@FAST
@given(st.binary(max_size=300))
def test_mission_files_random_bytes(data):
    _load_any(_write("r.waypoints", data), load_wpl, load_plan, load_mission)
    _load_any(_write("r.plan", data), load_mission)


@FAST
@given(st.one_of(st.text(max_size=200), st.text(max_size=200).map(lambda t: "QGC WPL 110\n" + t)))
def test_wpl_random_text(text):
    _load_any(_write("t.waypoints", text), load_wpl)


@FAST
@given(st.data())
def test_wpl_mutated_valid_file(data):
    text = _mutate_tokens(data.draw, VALID_WPL, "\t")
    _load_any(_write("m.waypoints", text), load_wpl, lambda p: load_wpl(p, home_is_item0=True),
              lambda p: load_wpl(p, home_is_item0=False))


@st.composite
def _mutated_plan(draw):
    plan = copy.deepcopy(VALID_PLAN)
    for _ in range(draw(st.integers(1, 4))):
        where = draw(st.sampled_from(["top", "mission", "item", "param", "home"]))
        if where == "top":
            plan[draw(st.sampled_from(["fileType", "mission", "version"]))] = draw(WEIRD)
        elif where == "mission" and isinstance(plan.get("mission"), dict):
            plan["mission"][draw(st.sampled_from(["items", "plannedHomePosition", "cruiseSpeed"]))] = draw(WEIRD)
        elif where == "item" and isinstance(plan.get("mission"), dict) and isinstance(plan["mission"].get("items"), list) \
                and plan["mission"]["items"]:
            items = plan["mission"]["items"]
            i = draw(st.integers(0, len(items) - 1))
            if isinstance(items[i], dict):
                key = draw(st.sampled_from(["type", "command", "frame", "params", "autoContinue", "doJumpId",
                                            "complexItemType", "AMSLAltAboveTerrain"]))
                if draw(st.booleans()):
                    items[i].pop(key, None)
                else:
                    items[i][key] = draw(WEIRD)
            else:
                items[i] = draw(WEIRD)
        elif where == "param" and isinstance(plan.get("mission"), dict) and isinstance(plan["mission"].get("items"), list):
            for it in plan["mission"]["items"]:
                if isinstance(it, dict) and isinstance(it.get("params"), list) and it["params"]:
                    it["params"][draw(st.integers(0, len(it["params"]) - 1))] = draw(WEIRD)
                    break
        elif isinstance(plan.get("mission"), dict):
            plan["mission"]["plannedHomePosition"] = draw(st.lists(WEIRD, max_size=4))
    return plan


def _json_dump(obj) -> str:
    return json.dumps(obj, allow_nan=True, default=str)


@FAST
@given(_mutated_plan())
def test_plan_mutated_valid_file(plan):
    _load_any(_write("m.plan", _json_dump(plan)), load_plan)


@FAST
@given(st.recursive(WEIRD, lambda c: st.one_of(st.lists(c, max_size=3),
                                               st.dictionaries(st.sampled_from(["fileType", "mission", "items", "type",
                                                                                 "params", "x"]), c, max_size=3)),
                    max_leaves=10))
def test_plan_random_json(obj):
    _load_any(_write("j.plan", _json_dump(obj)), load_plan)


# -- parameter files ----------------------------------------------------------------------

TABLE = build_param_table()
VALID_PARAMS = format_param_file(TABLE)


def _check_report(rep: LoadReport, table) -> None:
    assert isinstance(rep, LoadReport)
    assert rep.summary().strip()
    for name, reason in rep.refused:
        assert reason.strip()
    for e in rep.errors:
        assert e.strip()
    for name in table:   # whatever was loaded, every value in force stays in its range
        v, spec = table.get(name), table.spec(name)
        assert math.isfinite(v) and table.check(name, v)[0] is not None, (name, v, spec)


@FAST
@given(st.text(max_size=300))
def test_parse_param_file_random_text(text):
    entries, errors = parse_param_file(text)
    assert all(isinstance(n, str) and isinstance(v, (int, float)) for n, v in entries)
    assert all(e.startswith("line ") for e in errors)


@FAST
@given(st.binary(max_size=300))
def test_load_params_random_bytes(data):
    table = build_param_table()
    _check_report(load_params(_write("r.parm", data), table), table)


@FAST
@given(st.data())
def test_load_params_mutated_valid_file(data):
    text = _mutate_tokens(data.draw, VALID_PARAMS, " ")
    table = build_param_table()
    _check_report(load_params(_write("m.parm", text), table), table)


_NAMES = list(TABLE)


@FAST
@given(st.lists(st.tuples(st.sampled_from(_NAMES),
                          st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                    st.integers(-2**80, 2**80),
                                    st.sampled_from(["nan", "inf", "1e39", "-1e39", "0x7fffffff", "0xffffffffffff"]))),
                min_size=1, max_size=8))
def test_load_params_known_names_any_values(rows):
    table = build_param_table()
    text = "\n".join(f"{n} {v}" for n, v in rows)
    _check_report(load_params(_write("k.parm", text), table), table)


# -- scenario TOML and vessel files -------------------------------------------------------

SCENARIOS = {p.stem: tomllib.loads(p.read_text()) for p in sorted(SCENARIO_DIR.glob("*.toml"))}
VESSELS = {p.stem: tomllib.loads(p.read_text()) for p in sorted(VESSEL_DIR.glob("*.toml"))
           if not p.stem.startswith("thrusters_")}


def _paths(obj, prefix=()):
    """Every (path) to a value in a nested dict (lists are values)."""
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    return out


@st.composite
def _mutated_toml(draw, docs):
    name = draw(st.sampled_from(sorted(docs)))
    data = copy.deepcopy(docs[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["value", "value", "value", "delete", "unknown"]))
        if action == "value":
            parent[path[-1]] = draw(TOML_WEIRD)
        elif action == "delete":
            del parent[path[-1]]
        else:
            parent[draw(st.text(min_size=1, max_size=6))] = draw(TOML_WEIRD)
    return name, data


def _scenario_and_compose(data, src="prop.toml"):
    try:
        sc = scenario_from_data(data, src, SCENARIO_DIR)
    except Exception as exc:  # noqa: BLE001
        _own_error(exc, ScenarioError)
        return
    try:
        compose(sc)
    except Exception as exc:  # noqa: BLE001
        _own_error(exc, ScenarioError)


@SLOW
@given(_mutated_toml(SCENARIOS))
def test_scenario_mutated_valid_files(case):
    _scenario_and_compose(case[1])


@SLOW
@given(st.dictionaries(st.sampled_from(["name", "t_final_s", "control_rate_hz", "substeps", "seed", "vessel",
                                        "controller", "sensors", "autopilot", "trajectory", "environment",
                                        "initial_state", "home", "sitl", "steady_after_s", "bogus"]),
                       TOML_WEIRD, max_size=6))
def test_scenario_random_tables(data):
    _scenario_and_compose(data)


def _raises_only(call, cls):
    try:
        call()
    except Exception as exc:  # noqa: BLE001
        _own_error(exc, cls)


@FAST
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_scenario_file_random_text_and_bytes(data):
    from core.scenario import load_scenario
    _raises_only(lambda: load_scenario(_write("s.toml", data)), ScenarioError)


@FAST
@given(_mutated_toml(VESSELS))
def test_vessel_mutated_valid_files(case):
    _raises_only(lambda: vessel_from_dict(case[1], "prop-vessel"), VesselFileError)


@FAST
@given(st.binary(max_size=200))
def test_vessel_file_random_bytes(data):
    _raises_only(lambda: load_vessel(_write("v.toml", data)), VesselFileError)



# -- regressions found by the properties above --------------------------------------------

def test_vessel_file_not_utf8_is_a_vessel_file_error():
    """Found by hypothesis: ``b'\\x80'`` raised UnicodeDecodeError from ``load_vessel``."""
    import pytest
    with pytest.raises(VesselFileError, match="not a text file"):
        load_vessel(_write("bad-vessel.toml", b"\x80"))


def test_scenario_file_not_utf8_is_a_scenario_error():
    import pytest
    from core.scenario import load_scenario
    with pytest.raises(ScenarioError, match="not a text file"):
        load_scenario(_write("bad-scenario.toml", b"\x80"))


def test_trajectory_type_not_a_string_is_a_scenario_error():
    """Found by hypothesis: ``[trajectory] type = []`` raised TypeError (unhashable) in compose."""
    import pytest
    data = copy.deepcopy(SCENARIOS["paper_circle"])
    data["trajectory"] = {"type": []}
    with pytest.raises(ScenarioError, match=r"\[trajectory\]\.type must be one of"):
        compose(scenario_from_data(data, "prop.toml", SCENARIO_DIR))


def test_controller_sub_table_not_a_table_is_a_scenario_error():
    """Found by hypothesis: ``[controller] asmc = false`` raised TypeError from compose."""
    import pytest
    data = copy.deepcopy(SCENARIOS["paper_circle"])
    data["controller"] = {"type": "asmc", "asmc": False}
    with pytest.raises(ScenarioError, match=r"\[controller\.asmc\] must be a table"):
        compose(scenario_from_data(data, "prop.toml", SCENARIO_DIR))
