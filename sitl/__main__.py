"""``python -m sitl``: the sitl process (see ``sitl.cli``)."""

import sys

from core.process_args import run_process
from sitl.cli import add_arguments, main

if __name__ == "__main__":
    sys.exit(run_process("sitl", "USV software-in-the-loop simulator", add_arguments, main))
