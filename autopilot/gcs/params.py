"""Moved to ``autopilot.params`` (encoding, spec, table, service, files); these names are
re-exported for branches written against the old path. New code imports the new modules."""

from autopilot.params.encoding import (  # noqa: F401
    INT_EXACT_MAX, MAV_COMP_ID_ALL, MAX_PARAMS, PARAM_ID_LEN, PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST, ParamType,
    decode_param_id, format_value, to_float32)
from autopilot.params.files import (  # noqa: F401
    MAX_FILE_BYTES, LoadReport, SaveReport, format_param_file, load_params, parse_param_file, save_params)
from autopilot.params.service import ParamResponse, ParamService, ParamServiceConfig  # noqa: F401
from autopilot.params.spec import ParamSpec  # noqa: F401
from autopilot.params.table import ParamChange, ParamTable, SetResult  # noqa: F401
