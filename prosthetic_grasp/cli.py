"""The `prosthetic-grasp` command line: rollout, train, evaluate."""

from __future__ import annotations

import os

# Headless rendering: choose EGL unless the user picked a backend or has a display.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from collections.abc import Sequence  # noqa: E402


class UsageError(Exception):
    """A mistake in what the user asked for: reported in one line, exit code 2."""


ROLLOUT_POLICIES = ("expert", "random", "close")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _rollout_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rollout", help="watch a scripted policy: success rate, returns, video, frames")
    p.add_argument("--policy", choices=ROLLOUT_POLICIES, default="expert", help="which policy acts")
    p.add_argument("--episodes", type=_positive_int, default=10, help="number of episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    p.add_argument("--obs-set", default="O0", help="observation set O0..O5")
    p.add_argument("--action-mode", default="synergy", help="synergy (1 command) or fingers (5)")
    p.add_argument("--video", default=None, help="write the first --video-episodes episodes to this .mp4/.gif")
    p.add_argument("--video-episodes", type=_positive_int, default=3, help="episodes in the video")
    p.add_argument("--frames", default=None, help="write four frames of a successful grasp to this .png")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=_cmd_rollout)


def _cmd_rollout(args: argparse.Namespace) -> int:
    from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
    from prosthetic_grasp.experiments.rollout import run_episode, run_episodes, write_frame_strip, write_video
    from prosthetic_grasp.expert import AlwaysClosePolicy, RandomPolicy, ScriptedExpert

    for flag, value, suffixes in (("--video", args.video, (".mp4", ".gif")), ("--frames", args.frames, (".png",))):
        if value is not None and not value.lower().endswith(suffixes):
            raise UsageError(f"{flag} {value!r} must end in {' or '.join(suffixes)}")
    render = args.video is not None or args.frames is not None
    try:
        env = ProstheticGraspEnv(
            obs_set=args.obs_set, action_mode=args.action_mode, render_mode="rgb_array" if render else None
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None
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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="prosthetic-grasp",
        description="A prosthetic hand learns to grasp: environment, scripted expert, SAC + imitation learning.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _rollout_parser(sub)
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
