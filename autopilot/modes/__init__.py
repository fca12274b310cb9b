"""The vehicle's modes, one class per mode (``base.Mode``), registered here in the order
error messages list them. A new mode: one module with its class, one line below."""

from .base import IDLE, Demand, Mode, ModeInputs
from .registry import describe_names, mode, mode_by_number, mode_names, register_mode

from .manual import ManualMode
from .hold import HoldMode
from .auto import AutoMode
from .guided import GuidedMode
from .rtl import RtlMode

register_mode(ManualMode)
register_mode(HoldMode)
register_mode(AutoMode)
register_mode(GuidedMode)
register_mode(RtlMode)

__all__ = ["IDLE", "Demand", "Mode", "ModeInputs", "describe_names", "mode", "mode_by_number", "mode_names",
           "register_mode"]
