"""`benchmark`: score any controller on the registered tasks (prosthetic_grasp/tasks.py) into a score card."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from prosthetic_grasp.cli.common import UsageError, check_file, check_workers, positive_int
from prosthetic_grasp.tasks import TASKS


def benchmark_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("benchmark", help="score a controller on the registered tasks: a score card (resumable)")
    p.add_argument("policy", metavar="POLICY",
                   help="a run directory (train or distill); a human-loso experiment folder, or a folder of run "
                   "directories (each subject of a reach task scored by the runs that held it out); an .onnx file "
                   "(export); module:function (a Python callable from observation to action); or a built-in expert "
                   "(paper, reach, open, object, ...)")
    p.add_argument("--tasks", default="all",
                   help=f"comma-separated task names, short (Paper, Reach-v1) or full ({', '.join(TASKS)}), or "
                   "all: every task the controller can take")  # fmt: skip
    p.add_argument("--workers", type=positive_int, default=1, help="parallel units (a subject, an item, 25 seeds)")
    p.add_argument("--engine", default="local", choices=["local", "ray"],
                   help="local: the process pool; ray: Ray tasks, here or on --address (pip install "
                   "'prosthetic-grasp[ray]')")  # fmt: skip
    p.add_argument("--address", default=None, help="with --engine ray: join this Ray cluster (HOST:PORT or auto)")
    p.add_argument("--out", type=Path, default=None, help="score card folder (default runs/benchmark/<policy>)")
    p.add_argument("--label", default="", help="the controller's name on a leaderboard (default: POLICY's name)")
    p.add_argument("--note", default="", help="what the controller is, in a sentence, for the leaderboard")
    p.add_argument("--checkpoint", default="final", choices=["final", "best"],
                   help="a trained controller's policy: final (policy.pt) or best (best_policy.pt, the kept one)")
    p.add_argument("--json", action="store_true", help="print the score card as JSON instead of Markdown")
    p.set_defaults(func=cmd_benchmark)


def leaderboard_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("leaderboard", help="one Markdown leaderboard from benchmark score cards")
    p.add_argument("cards", metavar="CARD_DIR", nargs="+",
                   help="folders written by 'benchmark' (score_card.json), or folders of them")
    p.add_argument("--out", type=Path, default=Path("docs/leaderboard.md"), help="the Markdown file to write")
    p.set_defaults(func=cmd_leaderboard)


def cmd_leaderboard(args: argparse.Namespace) -> int:
    from prosthetic_grasp.experiments.studies.leaderboard import LeaderboardError, write_leaderboard

    check_file("--out", str(args.out), (".md",))
    try:
        n = write_leaderboard([Path(c) for c in args.cards], args.out)
    except LeaderboardError as exc:
        raise UsageError(str(exc)) from None
    print(f"leaderboard: {args.out} ({n} score cards)")
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from prosthetic_grasp.experiments.studies.benchmark import plan_benchmark, run_benchmark
    from prosthetic_grasp.experiments.studies.controllers import BenchmarkError, ControllerCrashed
    from prosthetic_grasp.experiments.studies.ray_engine import RayEngineError

    if args.engine != "ray" or args.address is None:  # a cluster may offer more CPUs than this machine
        check_workers(args.workers)
    if args.address and args.engine != "ray":
        raise UsageError("--address joins a Ray cluster: add --engine ray")
    name = Path(args.policy.rstrip("/")).name.replace(":", "-") or "policy"
    out = args.out or Path("runs/benchmark") / name
    try:
        plan = plan_benchmark(args.policy, args.tasks, out, args.label, args.note, args.checkpoint)
    except (BenchmarkError, FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc).splitlines()[0]) from None
    try:
        with tqdm(total=len(plan.jobs), unit="unit", desc="benchmark") as bar:
            card = run_benchmark(plan, args.workers, on_done=lambda i, rows: bar.update(), engine=args.engine,
                                 address=args.address)  # fmt: skip
    except RayEngineError as exc:
        raise UsageError(str(exc)) from None
    except ControllerCrashed as crash:  # the lab's traceback, then one line; finished units stay, no card
        print(str(crash), file=sys.stderr)
        print(f"prosthetic-grasp benchmark: error: {str(crash).splitlines()[0]} (the units already scored are kept "
              f"in {out}; no score card was written)", file=sys.stderr)  # fmt: skip
        return 1
    if args.json:
        print(json.dumps(card, indent=1))
    else:
        print((out / "score_card.md").read_text(), end="")
        print(f"score card: {out / 'score_card.json'}, {out / 'score_card.md'}")
    return 0
