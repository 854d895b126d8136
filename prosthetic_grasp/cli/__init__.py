"""The `prosthetic-grasp` command line: each command parses its flags, calls one function, and prints.

The work lives where it belongs (env/, expert/, experiments/); here, a mistake in what the user asked for becomes
one line on stderr and exit code 2. Flags of settings are made from their declarations (`flags.add_flags` over
`EnvOptions`, `TrainConfig` and `DistillConfig`). One module per family of commands: `world` (rollout, demos,
objects, hand, doctor), `train` (train, distill, export, clean), `evaluate` (evaluate, figure), `studies`
(experiment, solvable) and `benchmark` (benchmark, leaderboard); `common` holds what they share. Imports are at
the top of each module, except those that bring in PyTorch, Ray, matplotlib or Minari (a second or more each,
benchmarks/cli_startup.py): those are made inside the command that needs them, so `--help` and a refused flag
stay instant.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from prosthetic_grasp import __version__
from prosthetic_grasp.cli.benchmark import benchmark_parser, leaderboard_parser
from prosthetic_grasp.cli.common import OneLineErrorParser, UsageError
from prosthetic_grasp.cli.evaluate import evaluate_parser, figure_parser
from prosthetic_grasp.cli.studies import experiment_parser, solvable_parser
from prosthetic_grasp.cli.train import clean_parser, distill_parser, export_parser, train_parser
from prosthetic_grasp.cli.world import demos_parser, doctor_parser, hand_parser, objects_parser, rollout_parser

__all__ = ["UsageError", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = OneLineErrorParser(
        prog="prosthetic-grasp",
        description="A prosthetic hand learns to grasp: environment, scripted expert, SAC + imitation learning.",
    )
    parser.add_argument("--version", action="version", version=f"prosthetic-grasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=OneLineErrorParser)
    for add in (rollout_parser, train_parser, evaluate_parser, experiment_parser, figure_parser, distill_parser,
                export_parser, demos_parser, clean_parser, solvable_parser, hand_parser, objects_parser,
                doctor_parser, benchmark_parser, leaderboard_parser):  # fmt: skip
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"prosthetic-grasp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"prosthetic-grasp {args.command}: interrupted", file=sys.stderr)
        return 130
