"""The parameter list and its mapping onto the frozen configuration objects."""

import dataclasses
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.config import AutopilotConfig
from autopilot.control.asmc import AsmcParams
from core.interface import ForceBox
from autopilot.control.los_pid import LosPidParams
from autopilot.control.rbf import GaussianGrid
from autopilot.control.smc_baseline import SmcParams
from autopilot.control.registry import CONTROLLERS as CTRL_TYPES
from autopilot.params.apply import ConfigParamTable, apply_changes, build_param_table, revert_refused
from autopilot.params.bindings import EXCLUDED_FIELDS, PARAM_FIELDS, param_values
from autopilot.params.configs import ParamConfigs, effective_configs
from autopilot.params.docs import markdown_table
from autopilot.params.settings import GcsFailsafe, GuidanceDefaults, ManualLimits
from autopilot.params.encoding import ParamType, to_float32
from autopilot.params.files import load_params
from autopilot.params.service import ParamService
from autopilot.params.table import ParamTable
from mavlink_wire import VEHICLE, encoder

PREFIXES = ("CTRL_", "FRC_", "FS_", "NAV_", "MAN_", "BATT_", "ASMC_", "SMC_", "LOS_", "ASMCX_", "FENCE_",
            # ArduPilot's own names, for the ground stations that read them (issue 22)
            "ARMING_", "RCMAP_", "RC1_", "RC2_", "RC3_", "RC4_", "RC5_", "RC6_", "RC7_", "RC8_", "MODE",
            "INS_ACCOFFS_", "COMPASS_", "RALLY_")

TABLE2 = {  # Qiu et al. 2019, Table 2 (errata row 4: zeta_1, zeta_2 are varsigma_1, varsigma_2)
    "ASMC_LAMBDA": 4.5, "ASMC_M": 2.0, "ASMC_GAMMA1": 0.1, "ASMC_GAMMA2": 0.1, "ASMC_EPS1": 1.0,
    "ASMC_EPS2": 0.05, "ASMC_RHO1": 0.1, "ASMC_RHO2": 0.1, "ASMC_BGAMMA1": 2.8, "ASMC_KAPPA1": 0.06,
    "ASMC_DU0": 0.1, "ASMC_BGAMMA2": 2.0, "ASMC_KAPPA2": 0.005, "ASMC_DR0": 0.1, "ASMC_VARSIGMA1": 10.0,
    "ASMC_PHI1": 0.8, "ASMC_VARSIGMA2": 5.0, "ASMC_PHI2": 0.5, "ASMC_KZETA_U": 4.0, "ASMC_SIGMA_U": 0.1,
    "ASMC_KS1": 1.0, "ASMC_KZETA_R": 4.0, "ASMC_SIGMA_R": 0.1, "ASMC_KS2": 1.0, "ASMC_A_U": 1.0,
    "ASMC_A_R": 1.0, "FRC_U_MIN": -250.0, "FRC_U_MAX": 250.0, "FRC_R_MIN": -450.0, "FRC_R_MAX": 450.0,
}


@pytest.fixture(scope="module")
def table():
    return build_param_table()


def fields_of(target):
    return {path: name for name, (t, path) in PARAM_FIELDS.items() if t == target}


# -- coverage and names ---------------------------------------------------------------------


@pytest.mark.parametrize("cls, target", [(AsmcParams, "asmc"), (SmcParams, "smc"), (LosPidParams, "los"),
                                         (ForceBox, "box"), (AutopilotConfig, "autopilot"),
                                         (GcsFailsafe, "gcs_failsafe"), (GuidanceDefaults, "guidance"),
                                         (ManualLimits, "manual")])
def test_every_field_is_a_parameter_or_a_documented_exclusion(cls, target):
    mapped = fields_of(target)
    for f in dataclasses.fields(cls):
        if f.name == "rbf":
            for sub in dataclasses.fields(GaussianGrid):
                key = f"rbf.{sub.name}"
                assert key in mapped or ("GaussianGrid", sub.name) in EXCLUDED_FIELDS, key
            continue
        assert f.name in mapped or (cls.__name__, f.name) in EXCLUDED_FIELDS, f.name


def test_exclusions_are_the_documented_ones():
    assert ("AsmcParams", "variant") in EXCLUDED_FIELDS
    assert {k for k in EXCLUDED_FIELDS if k[0] == "GaussianGrid"} == {
        ("GaussianGrid", "centres_u"), ("GaussianGrid", "centres_v"), ("GaussianGrid", "centres_r")}
    asmc = fields_of("asmc")
    assert {"rbf.width_u", "rbf.width_v", "rbf.width_r"} <= set(asmc)
    # every other AsmcParams scalar is exposed
    scalars = [f.name for f in dataclasses.fields(AsmcParams) if f.name not in ("rbf", "variant")]
    assert all(name in asmc for name in scalars)
    for name in ("ASMC_LAMBDA", "ASMC_M", "ASMC_GAMMA1", "ASMC_KS2", "ASMC_B_U"):
        assert name in PARAM_FIELDS


def test_names_unique_short_and_prefixed(table):
    names = list(table)
    assert len(names) == len(set(names)) == len(table.specs) == len(PARAM_FIELDS)
    for n in names:
        assert len(n) <= 16 and n.startswith(PREFIXES), n
    for n in ("CTRL_TYPE", "CTRL_RATE_HZ", "FRC_U_MAX", "FRC_U_MIN", "FRC_R_MAX", "FRC_R_MIN",
              "FS_NAV_TIMEOUT", "FS_GCS_TIMEOUT", "FS_GCS_ENABLE", "FS_ACTION", "NAV_SPEED", "NAV_ACCEPT_R",
              "NAV_TURN_R", "NAV_ACCEL", "MAN_THR_MAX", "MAN_YAW_MAX"):
        assert n in table, n
    assert "FS_GCS_ACTION" not in table            # renamed (autopilot/params/renames.py)


def test_specs_have_units_descriptions_and_reset_notes(table):
    units = {s.name: s.unit for s in table.specs}
    assert units["ASMC_LAMBDA"] == "m/s" and units["FRC_R_MAX"] == "N m" and units["FS_NAV_TIMEOUT"] == "s"
    assert units["NAV_ACCEL"] == "m/s^2" and units["MAN_THR_MAX"] == "N" and units["CTRL_RATE_HZ"] == "Hz"
    for s in table.specs:
        assert s.description.strip() and s.reset.strip(), s.name
    assert "restart" in table.spec("CTRL_RATE_HZ").reset
    assert "initial state" in table.spec("CTRL_TYPE").reset
    assert "kept" in table.spec("ASMC_LAMBDA").reset


# -- defaults --------------------------------------------------------------------------------


def test_defaults_are_the_dataclass_defaults(table):
    for name, value in TABLE2.items():
        assert table.spec(name).default == value, name
        assert table.get(name) == to_float32(value), name
    configs = ParamConfigs()
    assert param_values(configs) == {s.name: s.default for s in table.specs}
    asmc, smc, los = AsmcParams(), SmcParams(), LosPidParams()
    for target, obj in (("asmc", asmc), ("smc", smc), ("los", los), ("autopilot", AutopilotConfig())):
        for path, name in fields_of(target).items():
            value = obj
            for p in path.split("."):
                value = getattr(value, p)
            spec = table.spec(name)
            if spec.type is ParamType.REAL32:
                assert spec.default == value, name
    assert table.get("ASMC_RBF_W_U") == 2.0 and table.get("ASMC_RBF_W_R") == to_float32(0.3)
    assert table.get("SMC_K_U") == 247.0 and table.get("LOS_RATE_P") == to_float32(13.8)
    assert table.get("FS_NAV_TIMEOUT") == 0.5 and table.get("FS_SRC_TIMEOUT") == 2.0
    assert table.get("CTRL_TYPE") == 0 and table.get("CTRL_RATE_HZ") == 50.0
    assert table.get("FS_GCS_ENABLE") == 0 and table.get("FS_ACTION") == 2 and table.get("LOS_RATE_FF_CPL") == 1
    assert table.get("MAN_THR_MAX") == 250.0 and table.get("MAN_YAW_MAX") == 450.0
    assert table.get("NAV_ACCEPT_R") == 2.0 and table.get("NAV_ACCEL") == 0.5
    assert table.spec("CTRL_TYPE").type is ParamType.INT32


def test_defaults_follow_a_scenario():
    from tools.compose import load_composed

    for name in ("paper_circle", "otter_survey", "otter_circle"):
        ap = load_composed(name).autopilot
        sc = ap.view
        configs = effective_configs(sc.controller, model=sc.model, box=sc.force_box,
                                    controller_table=sc.controller_table, smc_gains=ap.smc_gains(),
                                    autopilot=ap.config, trajectory=ap.make_trajectory(),
                                    control_rate_hz=sc.control_rate_hz)
        # the same objects the registry builds
        assert ap.make_controller("asmc").params == dataclasses.replace(configs.asmc, variant="paper")
        assert ap.make_controller("asmc_corrected").params == dataclasses.replace(configs.asmc, variant="corrected")
        assert ap.make_controller("smc_baseline").params == configs.smc
        assert ap.make_controller("los_pid").params == configs.los
        t = build_param_table(configs)
        assert t.get("CTRL_TYPE") == CTRL_TYPES.index(sc.controller)
        assert t.get("FRC_U_MIN") == sc.force_box.tau_u_min_N
        if name == "otter_survey":
            assert t.get("ASMC_LAMBDA") == 1.0 and t.get("ASMC_RBF_W_U") == to_float32(0.6429)
            assert t.get("FRC_U_MIN") == -134.0 and t.get("FRC_R_MAX") == 74.0
            assert t.get("MAN_THR_MAX") == 240.0
            assert t.get("NAV_SPEED") == 1.5 and t.get("NAV_TURN_R") == 10.0
            assert t.get("LOS_LA_MIN") == 8.0 and t.get("LOS_RATE_FF_CPL") == 0
            assert t.get("SMC_K_U") == to_float32(ap.smc_gains()[0])
        if name == "paper_circle":
            assert t.get("NAV_SPEED") == 9.0 and t.get("CTRL_TYPE") == 0


def test_explicit_arguments_and_out_of_range_configuration():
    box = ForceBox(-100.0, 200.0, -30.0, 40.0)
    t = build_param_table(controller="los_pid", box=box, asmc=AsmcParams(lam=2.0))
    assert t.get("CTRL_TYPE") == 3 and t.get("FRC_U_MAX") == 200.0 and t.get("ASMC_LAMBDA") == 2.0
    assert t.get("MAN_THR_MAX") == 200.0 and t.get("MAN_YAW_MAX") == 40.0  # manual follows the box
    assert isinstance(t, ParamTable) and isinstance(t, ConfigParamTable)
    with pytest.raises(ValueError, match="ASMC_LAMBDA"):
        build_param_table(asmc=AsmcParams(lam=500.0))
    with pytest.raises(ValueError, match="min < 0 < max"):
        ParamConfigs(box=ForceBox(0.0, 10.0, -1.0, 1.0))
    with pytest.raises(TypeError, match="asmc"):
        ParamConfigs(asmc=SmcParams())
    with pytest.raises(ValueError, match="controller"):
        ParamConfigs(controller="pid")


# -- refusals --------------------------------------------------------------------------------


@pytest.mark.parametrize("name, value", [("ASMC_LAMBDA", 0.0), ("ASMC_LAMBDA", 1e9), ("ASMC_EPS2", -1.0),
                                         ("CTRL_TYPE", 5), ("CTRL_TYPE", 1.5), ("FS_ACTION", 3),
                                         ("FS_GCS_ENABLE", 3), ("BATT_MONITOR", 4), ("COMPASS_DEV_ID", 1),
                                         ("FRC_U_MIN", 10.0), ("FS_NAV_TIMEOUT", math.nan),
                                         ("LOS_RATE_FF_CPL", 2), ("NAV_SPEED", 0.0)])
def test_out_of_range_is_refused(name, value):
    t = build_param_table()
    before = t.get(name)
    r = t.set(name, value)
    assert not r.ok and r.value_in_force == before and name in r.reason
    configs = ParamConfigs()
    res = apply_changes(configs, {name: value})
    assert res.configs is configs and not res.applied
    assert [x.name for x in res.refused] == [name] and res.refused[0].value_in_force == before


def test_unknown_parameter_refused():
    configs = ParamConfigs()
    res = apply_changes(configs, {"ASMC_NOPE": 1.0, 7: 1.0})
    assert res.configs is configs and len(res.refused) == 2
    assert res.refused[0].value_in_force is None and "unknown" in res.refused[0].reason


@pytest.mark.parametrize("name", ["FRC_U_MIN", "FRC_U_MAX", "FRC_R_MIN", "FRC_R_MAX"])
def test_force_box_must_keep_zero_inside(name):
    t = build_param_table()
    before = t.get(name)
    r = t.set(name, 0.0)  # inside the range, refused by the box rule
    assert not r.ok and r.value_in_force == before and "min < 0 < max" in r.reason
    assert t.pending_changes() == ()
    configs = ParamConfigs()
    res = apply_changes(configs, {name: 0.0, "ASMC_LAMBDA": 3.0})
    assert res.configs.box is configs.box and res.configs.asmc.lam == 3.0
    assert [x.name for x in res.refused] == [name] and "min < 0 < max" in res.refused[0].reason
    # a valid change of the same limit goes through
    assert t.set(name, before / 2).ok


def test_dataclass_refusal_is_reported_and_old_values_kept(monkeypatch):
    configs = ParamConfigs()
    original = AsmcParams.__post_init__

    def strict(self):  # stands in for any combination a dataclass refuses
        original(self)
        if self.B_u != self.D_u:
            raise ValueError("asmc: B_u must equal D_u")

    monkeypatch.setattr(AsmcParams, "__post_init__", strict)
    res = apply_changes(configs, {"ASMC_B_U": 5.0, "ASMC_LAMBDA": 3.0})
    assert [r.name for r in res.refused] == ["ASMC_B_U"]
    assert res.refused[0].reason == "ASMC_B_U: asmc: B_u must equal D_u"
    assert res.refused[0].value_in_force == 10.0
    assert res.configs.asmc.B_u == 10.0 and res.configs.asmc.lam == 3.0
    # together, the combination is valid
    both = apply_changes(configs, {"ASMC_B_U": 5.0, "ASMC_D_U": 5.0})
    assert both.ok and both.configs.asmc.B_u == both.configs.asmc.D_u == 5.0
    # the table refuses the set itself and keeps the value in force
    t = build_param_table()
    r = t.set("ASMC_B_U", 5.0)
    assert not r.ok and r.value_in_force == 10.0 and "B_u must equal D_u" in r.reason


def test_revert_refused_puts_the_value_in_force_back():
    t = ParamTable(build_param_table().specs)  # a plain table: no set-time combination check
    configs = ParamConfigs()
    assert t.set("FRC_U_MAX", 0.0).ok and t.set("ASMC_LAMBDA", 3.0).ok
    res = apply_changes(configs, t.pending_changes())
    assert res.applied == ("ASMC_LAMBDA",) and [r.name for r in res.refused] == ["FRC_U_MAX"]
    assert revert_refused(t, res) == ("FRC_U_MAX",)
    assert t.get("FRC_U_MAX") == 250.0
    again = apply_changes(res.configs, t.pending_changes())  # the revert is no change
    assert again.configs is res.configs and again.ok


# -- applying changes ------------------------------------------------------------------------


def test_apply_changes_returns_new_objects_and_keeps_the_others():
    configs = ParamConfigs()
    res = apply_changes(configs, {"ASMC_LAMBDA": 3.0, "ASMC_RBF_W_V": 2.5})
    new = res.configs
    assert new is not configs and res.ok and res.applied == ("ASMC_LAMBDA", "ASMC_RBF_W_V")
    assert new.asmc == dataclasses.replace(configs.asmc, lam=3.0,
                                           rbf=dataclasses.replace(configs.asmc.rbf, width_v=2.5))
    assert new.asmc.rbf.centres_u == configs.asmc.rbf.centres_u
    for name in ("smc", "los", "box", "autopilot", "gcs_failsafe", "guidance", "manual"):
        assert getattr(new, name) is getattr(configs, name), name
    assert configs.asmc.lam == 4.5  # the old objects are untouched
    assert dict(res.resets)["ASMC_LAMBDA"] == build_param_table().spec("ASMC_LAMBDA").reset
    assert not res.controller_switched and res.restart_required == ()


def test_each_group_maps_to_its_object():
    configs = ParamConfigs()
    cases = {
        "FRC_U_MAX": ("box", "tau_u_max_N", 300.0), "FS_NAV_TIMEOUT": ("autopilot", "nav_timeout_s", 1.0),
        "FS_SRC_TIMEOUT": ("autopilot", "source_timeout_s", 3.0),
        "FS_GCS_TIMEOUT": ("gcs_failsafe", "timeout_s", 10.0), "NAV_SPEED": ("guidance", "speed_mps", 2.0),
        "NAV_ACCEPT_R": ("guidance", "acceptance_radius_m", 3.0), "NAV_TURN_R": ("guidance", "turn_radius_m", 5.0),
        "NAV_ACCEL": ("guidance", "accel_mps2", 0.25), "MAN_THR_MAX": ("manual", "thrust_max_N", 100.0),
        "MAN_YAW_MAX": ("manual", "yaw_max_Nm", 50.0), "SMC_K_U": ("smc", "k_u_N", 100.0),
        "LOS_RATE_P": ("los", "rate_kp_Nms_per_rad", 20.0),
    }
    for name, (target, fname, value) in cases.items():
        res = apply_changes(configs, {name: value})
        assert res.applied == (name,)
        assert getattr(getattr(res.configs, target), fname) == value
        others = [m for m in ("asmc", "smc", "los", "box", "autopilot", "gcs_failsafe", "guidance", "manual")
                  if m != target]
        assert all(getattr(res.configs, m) is getattr(configs, m) for m in others), name


def test_enums_and_booleans():
    configs = ParamConfigs()
    assert configs.controller == "asmc" and configs.asmc.variant == "paper"
    for i, name in enumerate(CTRL_TYPES):
        res = apply_changes(configs, {"CTRL_TYPE": i})
        assert res.configs.controller == name and res.controller_switched == (i != 0)
        assert param_values(res.configs)["CTRL_TYPE"] == i
    corrected = apply_changes(configs, {"CTRL_TYPE": 1}).configs
    assert corrected.asmc.variant == "corrected" and corrected.asmc.lam == configs.asmc.lam
    los = apply_changes(configs, {"CTRL_TYPE": 3}).configs
    assert los.asmc is configs.asmc and los.smc is configs.smc
    back = apply_changes(los, {"CTRL_TYPE": 1.0}).configs
    assert back.controller == "asmc_corrected" and back.asmc.variant == "corrected"
    res = apply_changes(configs, {"FS_ACTION": 1, "ASMC_DZ_RULE": 1, "ASMC_VDOT_SRC": 1, "LOS_RATE_FF_CPL": 0})
    assert res.configs.gcs_failsafe.action == "rtl"
    assert res.configs.asmc.dead_zone_rule == "paper" and res.configs.asmc.v_dot_source == "model"
    assert res.configs.los.rate_ff_coupling is False
    assert apply_changes(configs, {"FS_ACTION": 0}).configs.gcs_failsafe.action == "none"
    assert apply_changes(configs, {"FS_GCS_ENABLE": 2}).configs.gcs_failsafe.enable == "on_except_auto"


def test_rate_change_waits_for_restart():
    res = apply_changes(ParamConfigs(), {"CTRL_RATE_HZ": 20.0})
    assert res.configs.control_rate_hz == 20.0 and res.restart_required == ("CTRL_RATE_HZ",)


def test_no_change_keeps_identity_and_values_are_decimal():
    configs = ParamConfigs()
    assert apply_changes(configs, {"ASMC_LAMBDA": 4.5, "ASMC_EPS2": to_float32(0.05)}).configs is configs
    assert apply_changes(configs, {}).configs is configs
    res = apply_changes(configs, {"ASMC_EPS2": to_float32(0.02)})  # what a GCS sends for 0.02
    assert res.configs.asmc.eps2 == 0.02


def test_round_trip_through_the_table_and_the_service():
    t = build_param_table()
    configs = t.base_configs
    mav = encoder(VEHICLE)
    svc = ParamService(t, mav)
    ok = svc.handle(mavlink2.MAVLink_param_set_message(1, 1, b"ASMC_GAMMA1", 0.2, 9))
    assert ok.set_result.ok and ok.messages[0].param_value == to_float32(0.2)
    bad = svc.handle(mavlink2.MAVLink_param_set_message(1, 1, b"FRC_R_MIN", 0.0, 9))
    assert not bad.set_result.ok and bad.messages[0].param_value == -450.0 and "FRC_R_MIN" in bad.notice
    assert t.set("CTRL_TYPE", 2).ok and t.set("LOS_SPD_I", 7.5).ok
    res = apply_changes(configs, t.pending_changes())
    assert res.ok and set(res.applied) == {"ASMC_GAMMA1", "CTRL_TYPE", "LOS_SPD_I"}
    assert res.configs.asmc.gamma1 == 0.2 and res.configs.controller == "smc_baseline"
    assert res.configs.los.speed_ki_N_per_m == 7.5 and res.configs.box is configs.box
    assert t.configs_in_force() == res.configs
    implied = param_values(res.configs)
    assert all(to_float32(float(implied[n])) == float(v) for n, v in t.snapshot().items())


def test_parameter_file_refusals_are_reported(tmp_path):
    path = tmp_path / "boat.parm"
    path.write_text("FRC_U_MAX 0\nASMC_LAMBDA 3.5\nCTRL_TYPE 3\n")
    t = build_param_table()
    report = load_params(path, t)
    assert report.applied == ("ASMC_LAMBDA", "CTRL_TYPE")
    assert [n for n, _ in report.refused] == ["FRC_U_MAX"]
    res = apply_changes(t.base_configs, t.pending_changes())
    assert res.configs.asmc.lam == 3.5 and res.configs.controller == "los_pid"


# -- documentation ---------------------------------------------------------------------------


def test_markdown_table_has_a_row_per_parameter(table):
    text = markdown_table(table)
    lines = text.strip().splitlines()
    assert lines[0].startswith("| Parameter |") and set(lines[1]) <= set("|-")
    rows = lines[2:]
    assert len(rows) == len(table)
    for spec, row in zip(table.specs, rows):
        assert row.startswith(f"| `{spec.name}` |") and row.count(" | ") >= 6
    lam = next(r for r in rows if "`ASMC_LAMBDA`" in r)
    assert "| 4.5 |" in lam and "m/s" in lam and "0.01 .. 50.0" in lam
    ctrl = next(r for r in rows if "`CTRL_TYPE`" in r)
    assert "0 (asmc)" in ctrl and "3 los_pid" in ctrl
    full = markdown_table(table, with_exclusions=True)
    assert "centres_u" in full and "AsmcParams.variant" in full


def test_revert_refused_lists_only_the_values_it_changed():
    from autopilot.params.apply import ApplyResult, Refusal
    t = ParamTable(build_param_table().specs)
    assert t.set("FRC_U_MAX", 0.0).ok
    res = ApplyResult(ParamConfigs(), refused=(
        Refusal("NO_SUCH", 1.0, None, "unknown"),            # unknown: nothing to put back
        Refusal("NO_SUCH_EITHER", 1.0, 2.0, "unknown"),      # not in the table
        Refusal("ASMC_LAMBDA", 99.0, 4.5, "out of range"),   # the table already holds 4.5
        Refusal("FRC_U_MAX", 0.0, 250.0, "sign"),            # put back: listed
    ))
    assert revert_refused(t, res) == ("FRC_U_MAX",)
    assert t.get("FRC_U_MAX") == 250.0 and t.get("ASMC_LAMBDA") == 4.5


def test_apply_changes_takes_pairs_and_the_last_value_of_a_name_wins():
    configs = ParamConfigs()
    res = apply_changes(configs, [("ASMC_LAMBDA", 3.0), ("ASMC_RBF_W_V", 2.5), ("ASMC_LAMBDA", 3.5)])
    assert res.ok and res.applied == ("ASMC_RBF_W_V", "ASMC_LAMBDA") and res.configs.asmc.lam == 3.5
    res = apply_changes(configs, [("NO_SUCH", 7.0), ("ASMC_LAMBDA", 999.0)])
    assert [(r.name, r.value, r.value_in_force) for r in res.refused] == [("NO_SUCH", 7.0, None),
                                                                          ("ASMC_LAMBDA", 999.0, 4.5)]
    res = apply_changes(configs, [(["ASMC_LAMBDA"], 1.0), (7, 1.0)])   # names that are not text
    assert [r.name for r in res.refused] == ["['ASMC_LAMBDA']", "7"] and res.configs is configs
    with pytest.raises(TypeError, match=r"^apply_changes needs a ParamConfigs, got dict$"):
        apply_changes({}, {})


def test_guidance_defaults_from_a_trajectory_keep_the_base_otherwise():
    base = dataclasses.replace(GuidanceDefaults(), speed_mps=1.5, turn_radius_m=7.0)

    class Circle:
        speed_mps = 2.5

    class Path:
        speed_mps, turn_radius_m = 3.0, 12.0

    g = GuidanceDefaults.from_trajectory(Circle(), base)
    assert (g.speed_mps, g.turn_radius_m) == (2.5, 7.0)
    g = GuidanceDefaults.from_trajectory(Path(), base)
    assert (g.speed_mps, g.turn_radius_m) == (3.0, 12.0)
    assert GuidanceDefaults.from_trajectory(object()) == GuidanceDefaults()
