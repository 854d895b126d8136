"""Commands that make and manage runs: `train`, `distill` a camera student, `export` a controller, `clean` runs.

PyTorch loads only once a command has checked what it was asked (seconds at first import), so a mistake is
refused at once: the learner's modules are imported inside the commands that train, distill, export or clean.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from prosthetic_grasp.cli.common import (
    UsageError,
    add_env_flags,
    add_run_flags,
    env_given,
    env_options,
    flag_message,
    load_policy,
    make_env,
)
from prosthetic_grasp.cli.flags import add_flags, flag_name, given_values
from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError
from prosthetic_grasp.env.options import EnvOptionError
from prosthetic_grasp.experiments.training.config import PRESETS, ConfigError, TrainConfig, make_config
from prosthetic_grasp.experiments.training.distill_config import DistillConfig
from prosthetic_grasp.experiments.training.run_dir import KEEP, RunDirError, RunInUseError, run_policy_file


def train_parser(sub: argparse._SubParsersAction) -> None:
    presets = "; ".join(f"{name}: {', '.join(f'{k}={v}' for k, v in o.items()) or 'Table II'}"
                        for name, o in PRESETS.items())  # fmt: skip
    p = sub.add_parser(
        "train",
        help="train SAC + imitation learning (Algorithm 1) into a run directory",
        description="Train SAC with the expert buffer mixed in at ratio beta. Every config field can be set; "
        f"defaults come from the preset ({presets}). A finished run keeps policy.pt, best_policy.pt, config.json, "
        "metrics.csv, learning_curve.png, tensorboard/ and its last checkpoint, with the replay buffers once as "
        "segments: enough to extend it (--resume RUN --episodes N); 'prosthetic-grasp clean' can remove that too.",
    )
    p.add_argument("--out", default=None, help="run directory (default runs/<preset>-<obs_set>-beta<beta>-seed<seed>)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue a run from its newest valid checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_flags(p, TrainConfig, "learning settings (left out: the preset's; [default] is the paper preset's)")
    add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    overrides = {**given_values(args, TrainConfig), **env_given(args)}
    if args.resume is None:
        try:  # a bad setting is refused before PyTorch is imported (seconds)
            make_config(**overrides)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None
    from prosthetic_grasp.agent.sac import TrainingDivergedError
    from prosthetic_grasp.experiments.training.trainer import resume_run, start_run

    try:
        if args.resume is not None:
            changed = sorted(set(overrides) - {"episodes", "frames"})
            if changed:
                raise UsageError(f"--resume keeps the run's saved config; drop {flag_name(changed[0])}")
            trainer, resumed = resume_run(Path(args.resume), overrides.get("episodes"), overrides.get("frames"))
            print(f"resuming {trainer.run_dir} at {trainer.frames} frames, {trainer.agent_episodes} episodes"
                  if resumed else f"no valid checkpoint in {trainer.run_dir}: starting it from the beginning",
                  file=sys.stderr)  # fmt: skip
        else:
            trainer = start_run(make_config(**overrides), Path(args.out) if args.out else None)
        row = trainer.run(progress=not args.no_progress)
    except (ConfigError, RunDirError, RunInUseError) as exc:
        raise UsageError(str(exc)) from None
    except (TrainingDivergedError, PhysicsDivergenceError) as exc:
        print(f"prosthetic-grasp train: stopped: {exc}; the checkpoints in {trainer.run_dir}/checkpoints are kept",
              file=sys.stderr)  # fmt: skip
        return 1
    run_dir = trainer.run_dir
    print(
        f"run {run_dir}: {row['agent_episodes']} agent episodes, {row['frames']} frames, "
        f"test return {row['test_return']:.1f}, test success {row['test_success']:.0%}, "
        f"best test success {trainer.best_test_success:.0%}, {row['wall_time_s'] / 60:.1f} min"
    )
    if trainer.diverged_episodes:
        n = trainer.diverged_episodes
        print(f"{n} episode{'s' if n > 1 else ''} diverged (MuJoCo's warning), ended there as failures")
    print(f"files: {run_dir}/policy.pt, best_policy.pt, metrics.csv, learning_curve.png, checkpoints/, tensorboard/")
    return 0


def distill_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "distill",
        help="distill a trained state policy into a palm-camera student (O6) by DAgger",
        description="The teacher (RUN_DIR's policy) acts first, then the student; the teacher labels every state "
        "the student reaches, and the student is trained on all of it. The student's world is the teacher's with "
        "--obs-set O6 and the environment flags given on top (e.g. --transport human, --randomization camera). "
        "--out is a run directory (evaluate and figure work on it); run the same command again to continue it.",
    )
    add_run_flags(p)
    p.add_argument("--out", required=True, metavar="DIR", help="the student's run directory")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_flags(p, DistillConfig, "distillation settings")
    add_env_flags(p, "the teacher's, with --obs-set O6")
    p.set_defaults(func=_cmd_distill)


def _cmd_distill(args: argparse.Namespace) -> int:
    from prosthetic_grasp.experiments.training.distill import distill, student_options
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy


    teacher = load_policy(args)
    try:
        config = DistillConfig(**given_values(args, DistillConfig))
        config.check()
        options = student_options(teacher, env_given(args, trained=True))
    except EnvOptionError as exc:
        raise UsageError(flag_message(exc)) from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    assert isinstance(teacher, TrainedPolicy)  # student_options refuses a camera student as teacher
    make_env(options).close()  # a bad option or no OpenGL fails here, before any episode
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r} is a file; choose a directory")
    try:
        distiller, resumed = distill(teacher, run_policy_file(args.run_dir, args.checkpoint), options, config, out,
                                     progress=not args.no_progress)  # fmt: skip
    except (ValueError, RunInUseError) as exc:
        raise UsageError(str(exc)) from None
    row = distiller.metrics[-1]
    print(f"{'continued' if resumed else 'distilled'} {out}: {row['iteration']} iterations, {row['frames']} frames, "
          f"student test success {row['test_success']:.0%} (teacher {row['teacher_test_success']:.0%}), "
          f"{row['wall_time_s'] / 60:.1f} min")  # fmt: skip
    print(f"files: {out}/policy.pt, best_policy.pt, metrics.csv, learning_curve.png; "
          f"evaluate it: prosthetic-grasp evaluate {out}")  # fmt: skip
    return 0


def export_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write a trained policy as one standalone ONNX or TorchScript file")
    add_run_flags(p)
    p.add_argument("--format", required=True, help="onnx (for prosthetic_grasp.runtime.GraspController) or torchscript")
    p.add_argument("--out", required=True, metavar="FILE", help="file to write (.onnx or .pt)")
    p.add_argument("--hand", default=None, help="the hand the controller is for: refused unless it is the run's own")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from prosthetic_grasp.experiments.deployment.export import export_policy, missing_requirement
    from prosthetic_grasp.experiments.training.trained_policy import TrainedPolicy

    problem = missing_requirement(args.format)  # before the policy loads
    if problem:
        raise UsageError(problem)
    policy = load_policy(args)
    if args.hand is not None:
        env_options(argparse.Namespace(hand=args.hand), policy.env_options, trained=True)
    try:
        out = export_policy(policy, args.format, args.out, source=f"{args.run_dir} ({args.checkpoint})")
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    inputs = f"{policy.n_obs} measurements" if isinstance(policy, TrainedPolicy) else "image and sensed vector"
    print(f"exported {args.format}: {out} ({inputs} -> {policy.n_act} command)")
    return 0


def clean_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "clean",
        help="shrink finished runs (or a sweep's finished trials) on disk; prints what it freed",
        description="Kept always: policy.pt, best_policy.pt, config.json, metrics.csv, the figures, tensorboard/. "
        "--keep resumable (default) also keeps the newest checkpoint and the replay segments it needs "
        "(train --resume can still extend the run); --keep policies removes checkpoints/. Unfinished runs "
        "and runs another process is training are never touched.",
    )
    p.add_argument("path", metavar="RUN_OR_SWEEP_DIR", help="a run directory ('train') or a sweep ('experiment')")
    p.add_argument("--keep", choices=KEEP, default="resumable", help="what to keep besides policies and metrics")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=_cmd_clean)


def _cmd_clean(args: argparse.Namespace) -> int:
    from prosthetic_grasp.experiments.training.cleaning import clean, describe

    try:
        report = clean(Path(args.path), args.keep)
    except (RunDirError, RunInUseError) as exc:
        raise UsageError(str(exc)) from None
    print(json.dumps(report.as_dict()) if args.json else describe(report))
    return 0
