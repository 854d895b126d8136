"""Commands that run studies over many trials or reaches: `experiment` (the paper's figures over seeds, leave one
subject out) and `solvable` (which recorded reaches, or objects, a family of scripted experts can grasp)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from prosthetic_grasp.cli.common import (
    UsageError,
    add_env_flags,
    add_world_flag,
    check_file,
    check_workers,
    env_given,
    env_options,
    flag_message,
    make_env,
    positive_int,
)
from prosthetic_grasp.cli.flags import parse_setting
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.studies.experiment import ENGINES, EXPERIMENT_NAMES, ExperimentError, run_experiment
from prosthetic_grasp.experiments.studies.solvability import (
    object_summary,
    object_summary_markdown,
    object_table,
    solvability_table,
    summary,
    summary_markdown,
    write_object_table,
    write_table,
)
from prosthetic_grasp.experiments.training.config import TrainConfig
from prosthetic_grasp.expert.scripted_expert import EXPERT_PRESETS, member_index


def experiment_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="a figure of the paper, or leave-one-subject-out, over seeds (resumable)")
    p.add_argument("name", choices=list(EXPERIMENT_NAMES),
                   help="fig4a: RL vs RL+IL; fig4b: beta; fig4c: observation sets; human-loso: on recorded reaches, "
                   "train on all subjects but one and test on that one, for each subject (preset human; --set "
                   "expert=fold-rule: each fold on the family member best on its training subjects); "
                   "daily-objects: the daily preset over seeds, each measured per item, on the cylinder and over "
                   "the robustness grid")  # fmt: skip
    p.add_argument("--seeds", type=positive_int, default=5, help="seeds per setting (0, 1, ...)")
    p.add_argument("--workers", type=positive_int, default=None, help="parallel trials (default: the cores)")
    p.add_argument("--engine", default="local",
                   help=f"{' or '.join(ENGINES)}: an embedded process pool, or Ray Tune "
                   "(pip install 'prosthetic-grasp[ray]')")  # fmt: skip
    p.add_argument(
        "--address",
        default=None,
        help="with --engine ray: join this Ray cluster (HOST:PORT or auto) instead of starting one here",
    )
    p.add_argument("--reaches", default=None, metavar="DIR",
                   help="human-loso: a directory of recordings in the shipped format (default: the shipped 512)")
    p.add_argument("--subjects", default=None, help="human-loso: the subjects taking part, e.g. 01,02,03 (default all)")
    p.add_argument("--checkpoint", default="final",
                   help="human-loso: the policy tested on the held-out subject, final or best (the checkpoint the "
                   "fold's tests on its training subjects chose; pair it with --set test_same_episodes=true); each "
                   "has its own files (held_out_best.csv, loso_best.*); daily-objects: the policy measured, "
                   "into TRIAL/evaluation-final or evaluation-best")  # fmt: skip
    p.add_argument("--hand", default=None,
                   help="the hand of every trial: ours (default), authors or a hand.toml (docs/hands.md); "
                   "a hand's scripted expert is the one its hand.toml declares")  # fmt: skip
    add_world_flag(p)
    p.add_argument("--out", default=None, help="experiment directory (default runs/<name>)")
    p.add_argument("--episodes", type=positive_int, default=None, help="budget per trial in agent episodes")
    p.add_argument("--frames", type=positive_int, default=None, help="budget per trial in agent frames")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="any other train config field for every trial, e.g. --set test_episodes=20")  # fmt: skip
    p.add_argument("--reuse", action="append", default=[], metavar="DIR",
                   help="take finished trials of the same config from this sweep dir, e.g. runs/fig4a (human-loso: "
                        "also its oracle tables, where its world is the same)")  # fmt: skip
    p.add_argument("--report-only", action="store_true",
                   help="train nothing: write the table, summary and figure of the trials finished so far")  # fmt: skip
    p.set_defaults(func=_cmd_experiment)


def _cmd_experiment(args: argparse.Namespace) -> int:
    try:
        base = {**env_given(args), **dict(parse_setting(item, TrainConfig, EnvOptions) for item in args.set)}
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.frames is not None:
        base["frames"] = args.frames
    elif args.episodes is not None:
        base["episodes"] = args.episodes
    if args.hand is not None:
        try:
            base["hand"] = EnvOptions(hand=args.hand).hand
        except ValueError as exc:
            raise UsageError(flag_message(exc)) from None
    for flag in ("reaches", "subjects"):
        if getattr(args, flag) is not None:
            if args.name != "human-loso":
                raise UsageError(f"--{flag} is for human-loso; for a figure use --set transport=human --set {flag}=...")
            base[flag] = getattr(args, flag)
    try:
        report = run_experiment(args.name, args.seeds, base=base, out=args.out and Path(args.out),
                                workers=args.workers, engine=args.engine, address=args.address,
                                reuse=[Path(d) for d in args.reuse], report_only=args.report_only,
                                checkpoint=args.checkpoint)  # fmt: skip
    except ExperimentError as exc:
        raise UsageError(str(exc)) from None
    if report.reused:
        print(f"reused {len(report.reused)} finished trial(s) from {', '.join(args.reuse)}: {', '.join(report.reused)}")
    for source in dict.fromkeys(report.oracle_from.values()):
        subjects = [s for s, src in report.oracle_from.items() if src == source]
        print(f"took the oracle tables of subject(s) {', '.join(subjects)} from {source} (the same world)")
    if report.finished < report.trials:
        print(f"{report.finished} of {report.trials} trials finished; the table and statistics cover those only")
    for setting, st in report.summary.items():
        r = st["final_return"]
        print(f"{setting:>10}: final return mean {r['mean']:.1f} [{r['mean_ci'][0]:.1f}, {r['mean_ci'][1]:.1f}], "
              f"IQM {r['iqm']:.1f}; episodes to 95 % success: {st['episodes_to_95']['reached']}/{st['seeds']} "
              f"seeds, median {st['episodes_to_95']['median']}")  # fmt: skip
    if report.headline:
        print(report.headline)
    print(f"results: {', '.join(map(str, report.files))}")
    for r in report.failed:
        print(f"trial {r['trial']} failed: {r['error']}", file=sys.stderr)
    if report.failed:
        print(f"prosthetic-grasp experiment: {len(report.failed)} trial(s) failed; run the same command again to "
              "retry them", file=sys.stderr)  # fmt: skip
        return 1
    return 0


def solvable_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solvable",
        help="which recorded reaches this hand can grasp: a family of scripted experts tried on each reach",
        description="Every member of the expert family (studies/solvability.py: gain, opening, closing target, "
        "closing distances; 48 members, the paper's expert first) tries each selected reach once, at one grasp "
        "point per reach. Writes the per-reach table (solvable, expert success, which members succeed) and "
        "prints, per subject, the paper's expert, the oracle (best member per reach) and the single member best "
        "on --train-subjects.",
    )
    p.add_argument("--out", default=None, metavar="FILE.csv",
                   help="the per-reach table (default solvable_reaches.csv; with --objects, solvable_objects.csv)")
    p.add_argument("--episodes", type=positive_int, default=20,
                   help="with --objects: episodes per item (the same reaches for every item)")  # fmt: skip
    p.add_argument("--workers", type=positive_int, default=1, help="reaches at once, in processes (at most the cores)")
    p.add_argument("--seed", type=int, default=70_000_000, help="grasp point of reach i drawn from seed + i")
    p.add_argument("--train-subjects", default="01,02,03,04,05,06",
                   help="subjects the single best member is chosen on (the others are held out)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    add_env_flags(p, "the paper's world, with --transport human")
    p.set_defaults(func=_cmd_solvable)


def _cmd_solvable(args: argparse.Namespace) -> int:
    objects = bool(args.objects)
    args.out = args.out or ("solvable_objects.csv" if objects else "solvable_reaches.csv")
    check_file("--out", args.out, (".csv",))
    check_workers(args.workers)
    if args.transport is None and not objects:
        args.transport = "human"
    options = env_options(args, EnvOptions())
    if objects:
        return _solvable_objects(options, args)
    if options.transport != "human":
        raise UsageError("solvable measures recorded reaches: drop --transport or give --transport human")
    make_env(options).close()  # the recordings load and the selection is not empty, before any episode
    rows = solvability_table(options, args.seed, args.workers)
    write_table(rows, Path(args.out))
    result = summary(rows, [s.strip() for s in args.train_subjects.split(",") if s.strip()])
    if args.json:
        print(json.dumps(result))
        return 0
    print(summary_markdown(result, args.train_subjects))
    print(f"table: {args.out}")
    return 0


def _solvable_objects(options: EnvOptions, args: argparse.Namespace) -> int:
    """`solvable --objects`: the expert family on every catalogue item, `--episodes` reaches each."""
    make_env(options).close()  # the world builds, before any episode
    rows = object_table(options, args.episodes, args.seed, args.workers)
    write_object_table(rows, Path(args.out))
    result = object_summary(rows, {name: member_index(v) for name, v in EXPERT_PRESETS.items() if name != "paper"})
    if args.json:
        print(json.dumps(result))
        return 0
    print(object_summary_markdown(result))
    print(f"table: {args.out}")
    return 0
