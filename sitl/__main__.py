"""``python -m sitl``: the SITL process (see ``sitl.process``)."""

import argparse
import sys

from sitl.process import add_arguments, main


def run(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sitl", description="USV software-in-the-loop simulator")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return main(args)
    except (ValueError, OSError) as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(run())
