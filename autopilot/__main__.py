"""``python -m autopilot``: the autopilot process (see ``autopilot.process``)."""

import argparse
import sys

from autopilot.process import add_arguments, main


def run(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m autopilot", description="USV autopilot")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return main(args)
    except (ValueError, OSError) as exc:
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(run())
