"""The controller registry: one entry per controller, read by every user."""

import dataclasses
import math

import pytest

from autopilot.config import AutopilotConfig
from autopilot.control import registry
from autopilot.control.asmc import AsmcParams
from autopilot.control.los_pid import LosPidParams
from autopilot.control.registry import ControllerEntry, DesignInputs
from autopilot.control.sliding_params import SlidingParams
from autopilot.control.smc_baseline import SmcBaseline, SmcParams, SmcState
from autopilot.params.configs import CONTROLLER_MEMBERS, ParamConfigs
from core.fields import field_spec, schema_rows
from core.interface import ForceBox, Measurement, NominalModel, Reference
from sitl.config import SitlConfig
from sitl.sensors import SensorConfig

MODEL, BOX, DT = NominalModel(), ForceBox(), 0.02


def test_names_and_ctrl_type_values_are_fixed():
    assert registry.CONTROLLERS == ("asmc", "asmc_corrected", "smc_baseline", "los_pid", "asmc_extended")
    assert [registry.entry(n).ctrl_type for n in registry.CONTROLLERS] == [0, 1, 2, 3, 4]
    assert registry.tables() == ("asmc", "smc_baseline", "los_pid", "asmc_extended")
    assert list(CONTROLLER_MEMBERS) == ["asmc", "smc", "los", "asmcx"]


def test_register_refuses_a_duplicate_or_a_gap():
    e = registry.entry("los_pid")
    with pytest.raises(ValueError, match="twice"):
        registry.register(e)
    with pytest.raises(ValueError, match="CTRL_TYPE"):
        registry.register(dataclasses.replace(e, name="other", ctrl_type=7))
    with pytest.raises(ValueError, match="different class"):
        registry.register(dataclasses.replace(e, name="other", ctrl_type=5, params_type=SmcParams))
    assert registry.CONTROLLERS == ("asmc", "asmc_corrected", "smc_baseline", "los_pid", "asmc_extended")


def test_asmc_and_smc_share_one_declaration_of_their_common_gains():
    shared = [f.name for f in dataclasses.fields(SlidingParams)]
    assert len(shared) == 15
    for cls in (AsmcParams, SmcParams):
        assert issubclass(cls, SlidingParams)
        assert [f.name for f in dataclasses.fields(cls)][:15] == shared
    a = AsmcParams(lam=3.0, g_min_mps=0.7)
    s = SmcParams.from_asmc(a, 1.0, 2.0)
    assert all(getattr(s, n) == getattr(a, n) for n in shared) and (s.k_u_N, s.k_r_Nm) == (1.0, 2.0)
    for cls in (AsmcParams, SmcParams):
        with pytest.raises(ValueError, match="rho1 must be >= 0"):
            cls(rho1=-1.0)
        with pytest.raises(ValueError, match="lam must be a finite number"):
            cls(lam=math.nan)


def test_variants_share_params_with_the_variant_fixed():
    inputs = DesignInputs(MODEL, {"asmc": {"lam": 3.0, "variant": "corrected"}})
    assert registry.controller_params("asmc", inputs) == AsmcParams(lam=3.0, variant="paper")
    assert registry.controller_params("asmc_corrected", inputs) == AsmcParams(lam=3.0, variant="corrected")
    # the baseline's shared gains come from [controller.asmc], its switching gains from the design
    smc = registry.controller_params("smc_baseline", DesignInputs(MODEL, {"asmc": {"lam": 3.0}}, lambda: (5.0, 6.0)))
    assert (smc.lam, smc.k_u_N, smc.k_r_Nm) == (3.0, 5.0, 6.0)
    assert ParamConfigs(controller="asmc_corrected").asmc.variant == "corrected"


def _run(ctrl, n=20):
    for k in range(n):
        ctrl.step(Measurement(0.0, 0.0, 0.0, 0.5, 0.0, 0.0), Reference(5.0, 1.0, 1.0, 0.0, 0.0, 0.0))
    return ctrl


def test_smc_state_is_explicit_and_carries_over_a_retune():
    old = _run(registry.make_controller("smc_baseline", MODEL, BOX, DT))
    assert isinstance(old.state, SmcState) and old.state.int_u_e_m != 0.0
    before = dataclasses.replace(old.state)
    new = registry.rebuild(old, "smc_baseline", dataclasses.replace(old.params, k_u_N=100.0), MODEL, BOX, False)
    assert isinstance(new, SmcBaseline) and new.params.k_u_N == 100.0 and new.state == before
    fresh = registry.rebuild(old, "smc_baseline", old.params, MODEL, BOX, True)
    assert fresh.state == SmcState()


@pytest.mark.parametrize("name", registry.CONTROLLERS)
def test_every_controller_retunes_with_its_state(name):
    old = _run(registry.make_controller(name, MODEL, BOX, DT))
    e = registry.entry(name)
    new = registry.rebuild(old, name, old.params, MODEL, BOX, False)
    assert new.state is old.state and new.name == old.name
    assert isinstance(new.params, e.params_type)


@pytest.mark.parametrize("cls", [AsmcParams, SmcParams, LosPidParams, ForceBox, AutopilotConfig,
                                 SitlConfig, SensorConfig])
def test_every_field_is_declared_with_a_unit_and_a_description(cls):
    declared = {d for d, *_ in schema_rows(cls)}
    for f in dataclasses.fields(cls):
        s = field_spec(f)
        assert s is not None, f"{cls.__name__}.{f.name} has no spec"
        assert isinstance(s.unit, str) and s.doc, f"{cls.__name__}.{f.name}"
    assert declared


def test_an_entry_is_all_a_controller_needs():
    e = registry.entry("los_pid")
    assert isinstance(e, ControllerEntry)
    assert e.params(DesignInputs(MODEL, {"los_pid": {"k_psi_per_s": 2.0}})).k_psi_per_s == 2.0
    assert e.description and e.param_prefix == "LOS" and e.table == "los_pid"


def test_an_experimental_entry_is_built_by_name_only():
    e = dataclasses.replace(registry.entry("los_pid"), name="los_pid_try", ctrl_type=None, table="los_pid_try",
                            param_prefix="LOSX")
    registry.register(e)
    try:
        assert registry.CONTROLLERS == ("asmc", "asmc_corrected", "smc_baseline", "los_pid", "asmc_extended")
        assert "los_pid_try" not in registry.tables()
        assert registry.make_controller("los_pid_try", MODEL, BOX, DT).params == LosPidParams.from_model(MODEL)
    finally:
        del registry.ENTRIES["los_pid_try"]
