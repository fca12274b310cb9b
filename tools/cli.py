"""``usv``: the umbrella command. Each subcommand lives in its own module of ``tools``.

Errors a user can cause (a bad scenario file, an unknown name, an unwritable folder) end
with a one-line message on stderr and exit code 2; nothing else is swallowed.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: subcommand -> module in ``tools`` exposing ``add_arguments(parser)`` and ``main(args) -> int``
SUBCOMMANDS = {
    "list": ("tools.listing", "list the shipped scenarios, vessels, controllers and trajectory types"),
    "run": ("tools.run", "run a scenario through the SITL and autopilot processes (the main job)"),
    "review": ("tools.review", "summarise a recording (run.rrd), write plots, open the viewer"),
    "reproduce": ("tools.reproduce", "reproduce the paper's Table 3 and Figures 3-10"),
    "sweep": ("tools.campaign.cli", "a grid or Monte Carlo campaign of a scenario, on all cores or a Dask cluster"),
    "trials": ("tools.trials.cli", "standard manoeuvring trials of a hull (turning circle, zig-zag, ...) with the IMO criteria"),
    "bench": ("tools.bench", "print speed figures as JSON"),
    "baselines": ("tools.baselines", "check (or --write) the published figures checked in as tests/baselines/*.json"),
    "sitl": ("sitl.cli", "the SITL process alone (python -m sitl)"),
    "autopilot": ("autopilot.cli", "the autopilot process alone (python -m autopilot)"),
}


class UsageError(Exception):
    """A user error: printed as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="usv", description="USV autopilot: adaptive sliding-mode tracking (Qiu et al. 2019)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    parser.set_defaults(subparsers={})
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        importlib.import_module(module).add_arguments(p)
        parser.get_default("subparsers")[name] = p
    return parser


def parse(parser: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """The arguments; a misspelt or unknown option is reported by the subcommand's own parser
    (its usage, exit 2), not the top level's."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = parser.get_default("subparsers").get(args.command) if args.command else None
        from core.process_args import unrecognized

        (sub or parser).error(unrecognized(sub or parser, extra))
    return args


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parse(parser, argv)
    if not args.command:
        parser.print_help()
        return 2
    module = importlib.import_module(SUBCOMMANDS[args.command][0])
    try:
        return int(module.main(args) or 0)
    except (UsageError, ValueError, OSError) as exc:
        print(f"usv {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"usv {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
