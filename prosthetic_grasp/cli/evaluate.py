"""Commands that measure a trained run: `evaluate` (fresh episodes, or a robustness, object or subject study) and
`figure` (Fig. 2's frames, Fig. 3's state space)."""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

from prosthetic_grasp.cli.common import (
    SCENE_CAMERAS,
    UsageError,
    add_env_flags,
    add_file_flags,
    add_run_flags,
    check_file,
    check_workers,
    env_options,
    flag_message,
    load_policy,
    make_env,
    positive_int,
)
from prosthetic_grasp.cli.flags import flag_name
from prosthetic_grasp.experiments.figures import (
    FIGURES,
    NoGraspError,
    grasp_frames_figure,
    object_frames_figure,
    state_space_figure,
)
from prosthetic_grasp.experiments.rollout import reach_summary, record_rollouts
from prosthetic_grasp.experiments.training.run_dir import run_policy_file

if TYPE_CHECKING:
    from prosthetic_grasp.env.options import EnvOptions
    from prosthetic_grasp.experiments.training.trained_policy import RunPolicy


def evaluate_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="success rate and mean return of a trained policy on fresh episodes")
    add_run_flags(p)
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=None,
        help="number of episodes (default 100; with --robustness, per cell and policy, default 30)",
    )
    p.add_argument("--seed", type=int, default=50_000_000, help="seed of the first episode (fresh by default)")
    add_file_flags(p, frames=False)
    p.add_argument(
        "--robustness",
        action="store_true",
        help="success of the policy and the expert under each perturbation family at graded levels; "
        "writes RUN_DIR/robustness.json and robustness.png",
    )
    p.add_argument("--families", default=None, help="with --robustness: comma-separated families (default all)")
    p.add_argument("--per-object", action="store_true",
                   help="success of the policy, the paper's expert and the expert 'object' on each item of the "
                   "run's --objects (or those given), --episodes each (default 30) on the same seeds; writes "
                   "RUN_DIR/objects.json")  # fmt: skip
    p.add_argument("--per-subject", action="store_true",
                   help="success of the policy and the best fixed closing rule (expert 'reach') on each recorded "
                   "subject of the run's reaches (or --subjects), --episodes each (default 30) on the same seeds, "
                   "with 95 %% intervals; writes RUN_DIR/subjects.json")  # fmt: skip
    p.add_argument("--workers", type=positive_int, default=None,
                   help="with --robustness, --per-object or --per-subject: cells measured at once, in processes "
                   "(default 1; at most the cores). Finished cells are kept in RUN_DIR/robustness_cells/ "
                   "(object_cells/, subject_cells/), so a study started again resumes")  # fmt: skip
    add_env_flags(p, "the run's own")
    p.set_defaults(func=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    check_file("--video", args.video, (".mp4", ".gif"))
    policy = load_policy(args)
    options = env_options(args, policy.env_options, trained=True)
    studies = [flag for flag in ("robustness", "per_object", "per_subject") if getattr(args, flag)]
    if len(studies) > 1:
        count = "two" if len(studies) == 2 else "three"
        raise UsageError(f"{' and '.join(flag_name(f) for f in studies)} are {count} studies: run one at a time")
    if studies:
        return _robustness(args, policy, options)
    for flag in ("families", "workers"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} needs --robustness, --per-object or --per-subject")
    env = make_env(options, render_mode="rgb_array" if args.video else None, camera=args.camera)
    summary, _ = record_rollouts(env, policy, args.episodes or 100, args.seed, video=args.video,
                                 video_episodes=args.video_episodes, description="evaluate")  # fmt: skip
    env.close()
    result = {k: summary.as_dict()[k] for k in ("success_rate", "mean_return", "episodes")}
    result |= {"transport": options.transport, **reach_summary(env)}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{run_policy_file(args.run_dir, args.checkpoint)}: success rate {result['success_rate']:.1%} over "
              f"{result['episodes']} episodes, mean return {result['mean_return']:.2f}")  # fmt: skip
    return 0


def _robustness(args: argparse.Namespace, policy: RunPolicy, options: EnvOptions) -> int:
    from prosthetic_grasp.experiments.studies.robustness import (  # imports matplotlib (about a second)
        robustness_table,
        run_per_object,
        run_per_subject,
        run_robustness,
    )

    study = "--robustness" if args.robustness else "--per-object" if args.per_object else "--per-subject"
    if args.video:
        raise UsageError(f"--video and {study} cannot be combined")
    if not args.robustness and args.families is not None:
        raise UsageError("--families needs --robustness")
    workers = args.workers or 1
    check_workers(workers)
    run_dir = Path(args.run_dir)
    key = hashlib.sha256(run_policy_file(run_dir, args.checkpoint).read_bytes()).hexdigest()[:16]
    try:
        if args.per_object:
            rows = run_per_object(run_dir, policy, options, args.episodes or 30, args.seed, workers, key)
        elif args.per_subject:
            rows = run_per_subject(run_dir, policy, options, args.episodes or 30, args.seed, workers, key)
        else:
            rows = run_robustness(run_dir, policy, options, args.episodes or 30, args.seed, args.families, workers,
                                  key)  # fmt: skip
    except ValueError as exc:
        raise UsageError(flag_message(exc)) from None
    if args.json:
        print(json.dumps(rows))
    else:
        print(robustness_table(rows))
        files = (("objects.json",) if args.per_object else ("subjects.json",) if args.per_subject
                 else ("robustness.json", "robustness.png"))  # fmt: skip
        print("files: " + ", ".join(str(run_dir / f) for f in files))
    return 0


def figure_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("figure", help="Fig. 2 (frames of a grasp) or Fig. 3 (state space) from a trained run")
    p.add_argument("kind", choices=FIGURES, help="frames: four frames of a successful grasp (with several --objects, "
                   "one lifted frame per item: RUN_DIR/fig2_objects.png); state-space: h vs d")  # fmt: skip
    add_run_flags(p)
    p.add_argument("--episodes", type=positive_int, default=10, help="state-space: episodes of each policy")
    p.add_argument("--seed", type=int, default=60_000_000, help="seed of the first episode")
    p.add_argument("--out", default=None,
                   help="PNG to write (default RUN_DIR/fig2_frames.png, fig2_objects.png or fig3_state_space.png)")
    p.add_argument("--camera", default="overview", choices=SCENE_CAMERAS,
                   help="frames: the camera that shows the grasp (palm: what the hand's own camera sees)")  # fmt: skip
    add_env_flags(p, "the run's own")
    p.set_defaults(func=_cmd_figure)


def _cmd_figure(args: argparse.Namespace) -> int:
    check_file("--out", args.out, (".png",))
    run_dir = Path(args.run_dir)
    policy = load_policy(args)
    options = env_options(args, policy.env_options, trained=True)
    make_env(options).close()  # a bad option fails here, before any episode
    if args.kind == "frames" and len(options.catalogue()) > 1:
        out = object_frames_figure(policy, options, args.seed, Path(args.out or run_dir / "fig2_objects.png"),
                                   camera=args.camera, title=f"{run_dir.name}: each item lifted")  # fmt: skip
    elif args.kind == "frames":
        try:
            out = grasp_frames_figure(policy, options, args.seed, Path(args.out or run_dir / "fig2_frames.png"),
                                      camera=args.camera)  # fmt: skip
        except NoGraspError as exc:
            raise UsageError(str(exc)) from None
    else:
        out = state_space_figure(policy, options, args.episodes, args.seed,
                                 Path(args.out or run_dir / "fig3_state_space.png"),
                                 title=f"{run_dir.name}: closure against distance")  # fmt: skip
    print(f"figure: {out}")
    return 0
