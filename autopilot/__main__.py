"""``python -m autopilot``: the autopilot process (see ``autopilot.cli``)."""

import sys

from drivers.signals import exit_on_stop_signals

exit_on_stop_signals()   # stopped while importing: no traceback (its StopFlag takes over in main)

from core.process_args import run_process  # noqa: E402
from autopilot.cli import add_arguments, main  # noqa: E402

if __name__ == "__main__":
    sys.exit(run_process("autopilot", "USV autopilot", add_arguments, main))
