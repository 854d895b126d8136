"""The `prosthetic-grasp` command line: rollout, train, evaluate, experiment, figure, export."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from prosthetic_grasp.env.options import EnvOptions


class UsageError(Exception):
    """A mistake in what the user asked for: reported in one line, exit code 2."""


ROLLOUT_POLICIES = ("expert", "random", "close")


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line ('prog: error: ...', exit code 2) without the usage dump."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _range(text: str) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH, got {text!r}") from None
    return low, high


def _env_option_types() -> dict[str, Callable[[str], Any]]:
    """How the text of each environment option's flag (or `--set NAME=VALUE`) is read: ranges as LOW,HIGH."""
    from dataclasses import fields

    from prosthetic_grasp.env.options import EnvOptions

    return {f.name: _range if isinstance(f.default, tuple) else type(f.default) for f in fields(EnvOptions)}


def _add_env_flags(p: argparse.ArgumentParser, defaults: str) -> None:
    """One flag per environment option (env/options.py); each left out keeps the option's `defaults`."""
    from dataclasses import fields

    from prosthetic_grasp.env.options import EnvOptions

    group = p.add_argument_group(f"environment options (left out: {defaults})")
    types = _env_option_types()
    for f in fields(EnvOptions):
        meta = f.metadata
        unit = f", {meta['unit']}" if meta["unit"] else ""
        kind = types[f.name]
        metavar = "LOW,HIGH" if kind is _range else None
        shown = ",".join(f"{v:g}" for v in f.default) if isinstance(f.default, tuple) else f.default
        group.add_argument("--" + f.name.replace("_", "-"), type=kind, default=None, metavar=metavar,
                           help=f"{meta['help']}{unit} [default: {shown!r}]")  # fmt: skip


def _env_options(args: argparse.Namespace, base: EnvOptions | None = None) -> EnvOptions:
    """`base` (a run's options, or the defaults) with the environment flags given on top."""
    from prosthetic_grasp.env.options import OPTION_NAMES, EnvOptionError, EnvOptions

    given = {name: getattr(args, name) for name in OPTION_NAMES if getattr(args, name, None) is not None}
    try:
        return (base or EnvOptions()).override(**given)
    except EnvOptionError as exc:
        message = str(exc).replace("transport='human'", "--transport human")
        first = message.split(" ", 1)[0]
        if first in OPTION_NAMES:  # name the flag the user typed
            message = "--" + first.replace("_", "-") + message[len(first) :]
        raise UsageError(message) from None


def _make_env(options: EnvOptions, **kwargs):
    """The environment, with a bad option reported as a usage error."""
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv

    try:
        return ProstheticGraspEnv(options, **kwargs)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _rollout_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rollout", help="watch a scripted policy: success rate, returns, video, frames")
    p.add_argument("--policy", choices=ROLLOUT_POLICIES, default="expert", help="which policy acts")
    p.add_argument("--episodes", type=_positive_int, default=10, help="number of episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    p.add_argument("--video", default=None, help="write the first --video-episodes episodes to this .mp4/.gif")
    p.add_argument("--video-episodes", type=_positive_int, default=3, help="episodes in the video")
    p.add_argument("--frames", default=None, help="write four frames of a successful grasp to this .png")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    _add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_rollout)


def _cmd_rollout(args: argparse.Namespace) -> int:
    from prosthetic_grasp.experiments.rollout import run_episode, run_episodes, write_frame_strip, write_video
    from prosthetic_grasp.expert import AlwaysClosePolicy, RandomPolicy, ScriptedExpert

    for flag, value, suffixes in (("--video", args.video, (".mp4", ".gif")), ("--frames", args.frames, (".png",))):
        if value is not None and not value.lower().endswith(suffixes):
            raise UsageError(f"{flag} {value!r} must end in {' or '.join(suffixes)}")
    render = args.video is not None or args.frames is not None
    options = _env_options(args)
    env = _make_env(options, render_mode="rgb_array" if render else None)
    n_act = env.action_space.shape[0]
    policy = {
        "expert": lambda: ScriptedExpert(n_actions=n_act),
        "random": lambda: RandomPolicy(n_actions=n_act, seed=args.seed),
        "close": lambda: AlwaysClosePolicy(n_actions=n_act),
    }[args.policy]()
    n_render = min(args.video_episodes, args.episodes) if args.video else 0
    summary = run_episodes(env, policy, args.episodes, args.seed, render_episodes=n_render, description=args.policy)
    if args.video:
        frames = [f for e in summary.episodes[:n_render] for f in e.frames]
        write_video(frames, args.video, fps=env.metadata["render_fps"])
    if args.frames:
        rendered = [e for e in summary.episodes if e.frames]
        grasp = next((e for e in rendered if e.success), None)
        if grasp is None:  # find one among the episodes that were not rendered
            grasp = next((e for e in summary.episodes if e.success), None)
            grasp = run_episode(env, policy, grasp.seed, render=True) if grasp else None
        if grasp is None:
            grasp = rendered[0] if rendered else run_episode(env, policy, args.seed, render=True)
            print("no successful episode: frames show a failed one", file=sys.stderr)
        write_frame_strip(grasp.frames, args.frames)
    env.close()
    result = summary.as_dict()
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"policy {args.policy}: success rate {result['success_rate']:.1%} over {result['episodes']} episodes, "
            f"mean return {result['mean_return']:.2f}, max return {result['max_return']:.0f}"
        )
        for flag, value in (("video", args.video), ("frames", args.frames)):
            if value:
                print(f"{flag}: {value}")
    return 0


def _parse_bool(text: str) -> bool:
    lowered = text.lower()
    if lowered in ("1", "true", "yes", "on"):
        return True
    if lowered in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _train_parser(sub: argparse._SubParsersAction) -> None:
    from prosthetic_grasp.experiments.training.config import PRESETS, TrainConfig, field_docs, field_types

    p = sub.add_parser(
        "train",
        help="train SAC + imitation learning (Algorithm 1) into a run directory",
        description="Train SAC with the expert buffer mixed in at ratio beta. Every config field can be set; "
        "defaults come from the preset (paper = Table II).",
    )
    p.add_argument("--out", default=None, help="run directory (default runs/<preset>-<obs_set>-beta<beta>-seed<seed>)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue a run from its newest valid checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    types, defaults = field_types(), TrainConfig()
    group = p.add_argument_group("learning settings (left out: the preset's)")
    for name, doc in field_docs().items():
        kind = types[name]
        extra = f" (choices: {', '.join(PRESETS)})" if name == "preset" else ""
        help_text = f"{doc}{extra} [default: {getattr(defaults, name)}]"
        flag = "--" + name.replace("_", "-")
        if kind is bool:
            group.add_argument(flag, type=_parse_bool, nargs="?", const=True, default=None, help=help_text)
        else:
            group.add_argument(flag, type=kind, default=None, help=help_text, metavar=name.upper())
    _add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from prosthetic_grasp.agent.sac import TrainingDivergedError
    from prosthetic_grasp.env.grasp_env import PhysicsDivergenceError
    from prosthetic_grasp.env.options import OPTION_NAMES
    from prosthetic_grasp.experiments.training.config import ConfigError, field_docs, make_config
    from prosthetic_grasp.experiments.training.trainer import RunDirError, RunInUseError, resume_run, start_run

    names = [*field_docs(), *OPTION_NAMES]
    overrides = {name: getattr(args, name) for name in names if getattr(args, name) is not None}
    try:
        if args.resume is not None:
            changed = sorted(set(overrides) - {"episodes", "frames"})
            if changed:
                raise UsageError(f"--resume keeps the run's saved config; drop --{changed[0].replace('_', '-')}")
            trainer, resumed = resume_run(Path(args.resume), overrides.get("episodes"), overrides.get("frames"))
            print(f"resuming {trainer.run_dir} at {trainer.frames} frames, {trainer.agent_stream.episodes} episodes"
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
    print(f"files: {run_dir}/policy.pt, best_policy.pt, metrics.csv, learning_curve.png, checkpoints/, tensorboard/")
    return 0


def _load_policy(run_dir: str, checkpoint: str):
    """A run's policy (`load_run_policy`), a missing or damaged file as a usage error."""
    from prosthetic_grasp.experiments.training.checkpoint import CorruptCheckpointError
    from prosthetic_grasp.experiments.training.trained_policy import load_run_policy

    try:
        return load_run_policy(run_dir, checkpoint)
    except (FileNotFoundError, CorruptCheckpointError) as exc:
        raise UsageError(str(exc)) from None


def _add_checkpoint_flag(p: argparse.ArgumentParser) -> None:
    from prosthetic_grasp.experiments.training.trained_policy import CHECKPOINT_CHOICES

    p.add_argument("--checkpoint", default="final", help=f"which policy: {CHECKPOINT_CHOICES}")


def _evaluate_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("evaluate", help="success rate and mean return of a trained policy on fresh episodes")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by 'train'")
    p.add_argument(
        "--episodes",
        type=_positive_int,
        default=None,
        help="number of episodes (default 100; with --robustness, per cell and policy, default 30)",
    )
    p.add_argument("--seed", type=int, default=50_000_000, help="seed of the first episode (fresh by default)")
    _add_checkpoint_flag(p)
    p.add_argument("--video", default=None, help="write the first --video-episodes episodes to this .mp4/.gif")
    p.add_argument("--video-episodes", type=_positive_int, default=3, help="episodes in the video")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument(
        "--robustness",
        action="store_true",
        help="success of the policy and the expert under each perturbation family at graded levels; "
        "writes RUN_DIR/robustness.json and robustness.png",
    )
    p.add_argument("--families", default=None, help="with --robustness: comma-separated families (default all)")
    _add_env_flags(p, "the run's own")
    p.set_defaults(func=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from prosthetic_grasp.experiments.rollout import run_episodes, write_video
    from prosthetic_grasp.experiments.training.trained_policy import run_policy_file

    run_dir = Path(args.run_dir)
    if args.video is not None and not args.video.lower().endswith((".mp4", ".gif")):
        raise UsageError(f"--video {args.video!r} must end in .mp4 or .gif")
    policy = _load_policy(args.run_dir, args.checkpoint)
    policy_file = run_policy_file(run_dir, args.checkpoint)
    options = _env_options(args, policy.env_options)
    if args.robustness:
        return _robustness(args, run_dir, policy, options)
    if args.families is not None:
        raise UsageError("--families needs --robustness")
    args.episodes = args.episodes or 100
    env = _make_env(options, render_mode="rgb_array" if args.video else None)
    n_render = min(args.video_episodes, args.episodes) if args.video else 0
    summary = run_episodes(env, policy, args.episodes, args.seed, render_episodes=n_render, description="evaluate")
    if args.video:
        write_video([f for e in summary.episodes[:n_render] for f in e.frames], args.video)
    env.close()
    result = {k: summary.as_dict()[k] for k in ("success_rate", "mean_return", "episodes")}
    result["transport"] = options.transport
    if options.transport == "human":
        result["reaches"] = [r.name for r in env.reaches] if len(env.reaches) <= 16 else len(env.reaches)
        result["subjects"] = sorted({r.subject for r in env.reaches})
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{policy_file}: success rate {result['success_rate']:.1%} over {result['episodes']} episodes, "
              f"mean return {result['mean_return']:.2f}")  # fmt: skip
    return 0


def _robustness(args: argparse.Namespace, run_dir, policy, options: dict) -> int:
    from prosthetic_grasp.experiments.atomic_files import atomic_write_text
    from prosthetic_grasp.experiments.studies.robustness import (
        check_families,
        families_for,
        robustness_grid,
        robustness_png,
        robustness_table,
    )
    from prosthetic_grasp.expert import ScriptedExpert

    if args.video:
        raise UsageError("--video and --robustness cannot be combined")
    try:
        families = (check_families([f.strip() for f in args.families.split(",") if f.strip()], options.transport)
                    if args.families else families_for(options.transport))  # fmt: skip
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    _make_env(options).close()  # a bad option fails here, before any episode
    policies = {"trained": lambda n: policy, "expert": lambda n: ScriptedExpert(n_actions=n)}
    rows = robustness_grid(options, policies, args.episodes or 30, args.seed, families)
    atomic_write_text(run_dir / "robustness.json", json.dumps(rows, indent=1))
    robustness_png(rows, run_dir / "robustness.png", title=f"{run_dir.name}: success under perturbations")
    if args.json:
        print(json.dumps(rows))
    else:
        print(robustness_table(rows))
        print(f"files: {run_dir / 'robustness.json'}, {run_dir / 'robustness.png'}")
    return 0


ENGINES = ("local", "ray")


def _experiment_parser(sub: argparse._SubParsersAction) -> None:
    from prosthetic_grasp.experiments.studies.sweeps import EXPERIMENTS

    p = sub.add_parser("experiment", help="reproduce a figure of the paper over seeds (resumable sweep)")
    p.add_argument("name", choices=list(EXPERIMENTS), help="fig4a: RL vs RL+IL; fig4b: beta; fig4c: observation sets")
    p.add_argument("--seeds", type=_positive_int, default=5, help="seeds per setting (0, 1, ...)")
    p.add_argument("--workers", type=_positive_int, default=None, help="parallel trials (default: the cores)")
    p.add_argument(
        "--engine",
        default="local",
        help="local: an embedded process pool; ray: Ray Tune (pip install 'prosthetic-grasp[ray]')",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --engine ray: join this Ray cluster (HOST:PORT or auto) instead of starting one here",
    )
    p.add_argument("--out", default=None, help="experiment directory (default runs/<name>)")
    p.add_argument("--episodes", type=_positive_int, default=None, help="budget per trial in agent episodes")
    p.add_argument("--frames", type=_positive_int, default=None, help="budget per trial in agent frames")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="any other train config field for every trial, e.g. --set test_episodes=20")  # fmt: skip
    p.add_argument("--reuse", action="append", default=[], metavar="DIR",
                   help="take finished trials of the same config from this sweep dir, e.g. runs/fig4a")  # fmt: skip
    p.add_argument("--report-only", action="store_true",
                   help="train nothing: write the table, summary and figure of the trials finished so far")  # fmt: skip
    p.set_defaults(func=_cmd_experiment)


def _cmd_experiment(args: argparse.Namespace) -> int:
    from pathlib import Path

    from prosthetic_grasp.experiments.studies import sweeps
    from prosthetic_grasp.experiments.studies.sweep_statistics import figure_png, markdown_table, summarize
    from prosthetic_grasp.experiments.training.config import ConfigError, field_types

    if args.engine not in ENGINES:
        raise UsageError(f"unknown engine {args.engine!r}; choose one of {', '.join(ENGINES)}")
    cores = sweeps.default_workers()
    workers = args.workers or cores
    if args.address is not None and args.engine != "ray":
        raise UsageError("--address needs --engine ray")
    if workers > cores and args.address is None:
        raise UsageError(f"--workers {workers} is more than the {cores} cores this machine gives; use at most {cores}")
    if args.engine == "ray":
        import importlib.util

        from prosthetic_grasp.experiments.studies.ray_engine import RayEngineError, _probe

        if importlib.util.find_spec("ray") is None:
            raise UsageError("--engine ray needs Ray: pip install 'prosthetic-grasp[ray]'")
        if args.address and args.address != "auto":
            try:
                _probe(args.address)
            except RayEngineError as exc:
                raise UsageError(str(exc)) from None
    base: dict = {}
    types = {**field_types(), **_env_option_types()}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or key not in types:
            raise UsageError(f"--set {item!r}: expected FIELD=VALUE with a train config field")
        try:
            base[key] = _parse_bool(value) if types[key] is bool else types[key](value)
        except (ValueError, argparse.ArgumentTypeError) as exc:
            raise UsageError(f"--set {item!r}: {exc}") from None
    if args.frames is not None:
        base["frames"] = args.frames
    elif args.episodes is not None:
        base["episodes"] = args.episodes
    trials = sweeps.make_trials(args.name, args.seeds)
    varied = sorted({k for t in trials for k, _ in t.overrides} & (set(base) | {"seed"}))
    if varied:
        raise UsageError(f"{args.name} sets {varied[0]} itself in each trial; drop --set {varied[0]}=...")
    try:  # every trial's config is checked before any trial starts
        for t in trials:
            sweeps.trial_config(t, base)
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out or f"runs/{args.name}")
    sources = [Path(d) for d in args.reuse]
    for source in sources:
        if not (source / "trials").is_dir():
            raise UsageError(f"--reuse {source}: no trials/ directory there; give an experiment directory")
        if source.resolve() == out.resolve():
            raise UsageError(f"--reuse {source} is this sweep's own --out; give another experiment directory")
    if args.report_only and not (out / "trials").is_dir():
        raise UsageError(f"--report-only: {out} has no trials yet; run the experiment first")
    try:
        sweeps.check_or_write_spec(out, sweeps.sweep_spec(args.name, args.seeds, base))
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    reused = sweeps.reuse_finished(out, trials, base, sources)
    if reused:
        print(f"reused {len(reused)} finished trial(s) from {', '.join(map(str, sources))}: {', '.join(reused)}")

    from tqdm import tqdm

    finished = sum(sweeps.is_finished(out, t) for t in trials)
    bar = tqdm(total=len(trials), initial=finished, unit="trial", desc=args.name, disable=args.report_only)
    if args.report_only:
        results = []
    elif args.engine == "ray":
        from prosthetic_grasp.experiments.studies.ray_engine import RayEngineError, run_ray

        try:
            results = run_ray(out, trials, base, workers, args.address, on_done=lambda r: bar.update(1))
        except RayEngineError as exc:
            bar.close()
            raise UsageError(str(exc)) from None
    else:
        results = sweeps.run_local(out, trials, base, workers, on_done=lambda r: bar.update(1))
    bar.close()
    failed = [r for r in results if r["status"] == "failed"]
    settings = [label for label, _ in sweeps.EXPERIMENTS[args.name]]
    rows = sweeps.collect_results(out, trials)
    finished = sum(sweeps.is_finished(out, t) for t in trials)
    if finished < len(trials):
        print(f"{finished} of {len(trials)} trials finished; the table and statistics cover those only")
    sweeps.write_results_csv(rows, out / "results.csv")
    if rows:
        summary = summarize(rows, settings)
        from prosthetic_grasp.experiments.atomic_files import atomic_write_text

        atomic_write_text(out / "summary.json", json.dumps(summary, indent=1))
        atomic_write_text(out / "summary.md", markdown_table(summary))
        figure_png(rows, settings, out / f"{args.name}.png", title=f"{args.name}: test return over seeds")
        for setting, st in summary.items():
            r = st["final_return"]
            print(f"{setting:>10}: final return mean {r['mean']:.1f} [{r['mean_ci'][0]:.1f}, {r['mean_ci'][1]:.1f}], "
                  f"IQM {r['iqm']:.1f}; episodes to 95 % success: {st['episodes_to_95']['reached']}/{st['seeds']} "
                  f"seeds, median {st['episodes_to_95']['median']}")  # fmt: skip
    print(f"results: {out}/results.csv, {out}/summary.json, {out}/summary.md, {out}/{args.name}.png")
    for r in failed:
        print(f"trial {r['trial']} failed: {r['error']}", file=sys.stderr)
    if failed:
        print(f"prosthetic-grasp experiment: {len(failed)} trial(s) failed; run the same command again to retry them",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


FIGURES = ("frames", "state-space")


def _figure_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("figure", help="Fig. 2 (frames of a grasp) or Fig. 3 (state space) from a trained run")
    p.add_argument("kind", choices=FIGURES, help="frames: four frames of a successful grasp; state-space: h vs d")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by 'train'")
    _add_checkpoint_flag(p)
    p.add_argument("--episodes", type=_positive_int, default=10, help="state-space: episodes of each policy")
    p.add_argument("--seed", type=int, default=60_000_000, help="seed of the first episode")
    p.add_argument("--out", default=None, help="PNG to write (default RUN_DIR/fig2_frames.png or fig3_state_space.png)")
    p.set_defaults(func=_cmd_figure)


def _cmd_figure(args: argparse.Namespace) -> int:
    from pathlib import Path

    from prosthetic_grasp.experiments.plots import state_space_png
    from prosthetic_grasp.experiments.rollout import run_episode, run_episodes, write_frame_strip
    from prosthetic_grasp.expert import ScriptedExpert

    run_dir = Path(args.run_dir)
    if args.out is not None and not args.out.lower().endswith(".png"):
        raise UsageError(f"--out {args.out!r} must end in .png")
    policy = _load_policy(args.run_dir, args.checkpoint)
    if args.kind == "frames":
        out = Path(args.out or run_dir / "fig2_frames.png")
        env = _make_env(_env_options(args, policy.env_options), render_mode="rgb_array")
        for i in range(20):  # the first successful episode; rendering only that one
            if run_episode(env, policy, args.seed + i).success:
                write_frame_strip(run_episode(env, policy, args.seed + i, render=True).frames, out)
                break
        else:
            env.close()
            raise UsageError("the policy succeeded in none of 20 episodes: no grasp to show")
        env.close()
    else:
        out = Path(args.out or run_dir / "fig3_state_space.png")
        env = _make_env(_env_options(args, policy.env_options))
        expert = ScriptedExpert(n_actions=env.action_space.shape[0])
        groups = {
            "expert": run_episodes(env, expert, args.episodes, args.seed, description="expert").episodes,
            "learned": run_episodes(env, policy, args.episodes, args.seed, description="learned").episodes,
        }
        state_space_png(groups, out, title=f"{run_dir.name}: closure against distance")
    print(f"figure: {out}")
    return 0


def _export_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write a trained policy as one standalone ONNX or TorchScript file")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by 'train'")
    p.add_argument("--format", required=True, help="onnx (for prosthetic_grasp.runtime.GraspController) or torchscript")
    p.add_argument("--out", required=True, metavar="FILE", help="file to write (.onnx or .pt)")
    _add_checkpoint_flag(p)
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from prosthetic_grasp.experiments.deployment.export import FORMATS, export_policy, missing_requirement

    problem = missing_requirement(args.format)
    if problem:
        raise UsageError(problem)
    if not args.out.endswith(FORMATS[args.format]):
        raise UsageError(f"--out {args.out!r} must end in {FORMATS[args.format]} for --format {args.format}")
    run_dir = Path(args.run_dir)
    policy = _load_policy(args.run_dir, args.checkpoint)
    out = export_policy(policy, args.format, args.out, source=f"{run_dir} ({args.checkpoint})")
    print(f"exported {args.format}: {out} ({policy.n_obs} measurements -> {policy.n_act} command)")
    return 0


def _demos_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demos", help="save scripted-expert episodes as a Minari dataset (for --expert-dataset)")
    p.add_argument("--episodes", type=_positive_int, required=True, help="number of expert episodes")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="datasets root; the dataset goes to DIR/prosthetic-grasp/"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    _add_env_flags(p, "the paper's world")
    p.set_defaults(func=_cmd_demos)


def _cmd_demos(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("minari") is None:
        raise UsageError("demos needs minari: pip install 'prosthetic-grasp[demos]'")
    from prosthetic_grasp.experiments.datasets.demos import record_demos

    options = _env_options(args)
    _make_env(options).close()  # a bad option fails here, before any episode
    try:
        path = record_demos(args.out, args.episodes, args.seed, options)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    from prosthetic_grasp.experiments.datasets.demos import open_dataset

    meta = open_dataset(path).storage.metadata
    print(f"dataset {meta['dataset_id']}: {meta['total_episodes']} episodes, {meta['total_steps']} steps, "
          f"expert success rate {meta['expert_success_rate']:.1%}; files: {path}")  # fmt: skip
    print(f"train from it: prosthetic-grasp train --expert-dataset {path}")
    return 0


def _doctor_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("doctor", help="what a bug report needs: versions, rendering backend, CPU (bf16, cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--no-render", action="store_true", help="skip the rendering check (a child process)")
    p.set_defaults(func=_cmd_doctor)


def _cmd_doctor(args: argparse.Namespace) -> int:
    from prosthetic_grasp.system_info import format_report, report

    r = report(render=not args.no_render)
    print(json.dumps(r) if args.json else format_report(r))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    from prosthetic_grasp import __version__

    parser = OneLineErrorParser(
        prog="prosthetic-grasp",
        description="A prosthetic hand learns to grasp: environment, scripted expert, SAC + imitation learning.",
    )
    parser.add_argument("--version", action="version", version=f"prosthetic-grasp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=OneLineErrorParser)
    _rollout_parser(sub)
    _train_parser(sub)
    _evaluate_parser(sub)
    _experiment_parser(sub)
    _figure_parser(sub)
    _export_parser(sub)
    _demos_parser(sub)
    _doctor_parser(sub)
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


if __name__ == "__main__":
    sys.exit(main())
