"""Moved to ``autopilot.params`` (settings, configs, bindings, apply, docs); these names are
re-exported for branches written against the old path. New code imports the new modules."""

from autopilot.control.registry import CONTROLLERS as CTRL_TYPES  # noqa: F401
from autopilot.params.apply import (  # noqa: F401
    ApplyResult, ConfigParamTable, Refusal, apply_changes, build_param_table, revert_refused)
from autopilot.params.bindings import (  # noqa: F401
    EXCLUDED_FIELDS, PARAM_FIELDS, RESTART_PARAMS, param_specs, param_values)
from autopilot.params.configs import DEFAULT_CONTROL_RATE_HZ, ParamConfigs, effective_configs  # noqa: F401
from autopilot.params.docs import markdown_table  # noqa: F401
from autopilot.params.settings import (  # noqa: F401
    GCS_ACTIONS, GcsFailsafe, GuidanceDefaults, ManualLimits, check_box_signs)
