"""``python -m autopilot``: the autopilot process (see ``autopilot.cli``)."""

import sys

from core.process_args import run_process
from autopilot.cli import add_arguments, main

if __name__ == "__main__":
    sys.exit(run_process("autopilot", "USV autopilot", add_arguments, main))
