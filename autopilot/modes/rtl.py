"""RTL: return to launch, a straight path to ``rtl_xy`` (home, the NED origin, by default).

Needs navigation; a GCS-loss failsafe in RTL leaves the boat in RTL.
"""

from __future__ import annotations

from .base import ModeInputs
from .goto import GoToMode


class RtlMode(GoToMode):
    name = "RTL"
    stays_on_gcs_loss = True

    def goal(self, inputs: ModeInputs):
        return inputs.rtl_xy
