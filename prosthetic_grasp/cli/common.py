"""What every command shares: the one-line usage error, the flags of the environment and of a run, and the checks
made before any work starts."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any, NoReturn

from prosthetic_grasp.cli.flags import add_flags, flag_name, given_values
from prosthetic_grasp.env.grasp_env import ProstheticGraspEnv
from prosthetic_grasp.env.options import POLICY_INPUT, WORLDS, EnvOptionError, EnvOptions
from prosthetic_grasp.experiments.rollout import check_output_file
from prosthetic_grasp.experiments.studies.process_pool import check_workers as check_worker_count
from prosthetic_grasp.experiments.training.run_dir import CHECKPOINT_CHOICES

if TYPE_CHECKING:
    from prosthetic_grasp.experiments.training.trained_policy import RunPolicy

SCENE_CAMERAS: tuple[str, ...] = ("overview", "top", "palm")
"""The cameras of the scene that videos and frames can be seen through (`--camera`)."""


class UsageError(Exception):
    """A mistake in what the user asked for: reported in one line, exit code 2."""


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line ('prog: error: ...', exit code 2) without the usage dump."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def add_env_flags(p: argparse.ArgumentParser, defaults: str) -> None:
    """One flag per environment option (env/options.py); each left out keeps the option's `defaults`; and --world."""
    add_flags(p, EnvOptions, f"environment options (left out: {defaults})")
    add_world_flag(p)


def add_world_flag(p: argparse.ArgumentParser) -> None:
    shown = "; ".join(f"{name}: " + (", ".join(f"{k}={v}" for k, v in o.items()) or "the paper's")
                      for name, o in WORLDS.items())  # fmt: skip
    p.add_argument("--world", default=None, choices=list(WORLDS),
                   help=f"a named world, its options set together (flags given beside it go on top): {shown}")


def env_given(args: argparse.Namespace, trained: bool = False) -> dict[str, Any]:
    """The environment options the command line gives: its --world's, then the flags given; for a trained
    policy (`trained`) the world leaves the policy's observation as it is (POLICY_INPUT)."""
    world = dict(WORLDS[args.world]) if getattr(args, "world", None) else {}
    if trained:
        world = {k: v for k, v in world.items() if k not in POLICY_INPUT}
    return {**world, **given_values(args, EnvOptions)}


def env_options(args: argparse.Namespace, base: EnvOptions | None = None, *, trained: bool = False) -> EnvOptions:
    """`base` (a run's options, or the defaults) with the environment flags given on top; `trained`: `base` is a
    trained policy's world, whose hand cannot change."""
    base = base or EnvOptions()
    try:
        return (base.for_run if trained else base.override)(**env_given(args, trained))
    except EnvOptionError as exc:
        raise UsageError(flag_message(exc)) from None


def flag_message(exc: Exception) -> str:
    """An option's error in the words of the command line: the option named by its flag."""
    option = getattr(exc, "option", None)
    message = str(exc).replace("transport='human'", "--transport human")
    if option and message.startswith(option):
        message = flag_name(option) + message[len(option) :]
    return message


def make_env(options: EnvOptions, **kwargs: Any) -> ProstheticGraspEnv:
    """The environment, with a bad option reported as a usage error."""
    try:
        return ProstheticGraspEnv(options, **kwargs)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def add_file_flags(p: argparse.ArgumentParser, frames: bool) -> None:
    p.add_argument("--video", default=None, help="write the first --video-episodes episodes to this .mp4/.gif")
    p.add_argument("--video-episodes", type=positive_int, default=3, help="episodes in the video")
    if frames:
        p.add_argument("--frames", default=None, help="write four frames of a successful grasp to this .png")
    p.add_argument("--camera", default="overview", choices=SCENE_CAMERAS,
                   help="the camera of the video and frames: the scene's overview, from above, or the one in the "
                   "palm (75 degrees field of view, looking along the palm normal)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def check_file(flag: str, path: str | None, suffixes: tuple[str, ...]) -> None:
    """An output file's name checked before any episode runs."""
    try:
        check_output_file(flag, path, suffixes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def check_workers(workers: int) -> None:
    """A worker count the cores allow, checked before any work."""
    try:
        check_worker_count(workers)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def add_run_flags(p: argparse.ArgumentParser) -> None:
    """RUN_DIR and --checkpoint: which policy of a run (`load_run_policy`), the same for every command."""
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by 'train'")
    p.add_argument("--checkpoint", default="final", help=f"which policy: {CHECKPOINT_CHOICES}")


def load_policy(args: argparse.Namespace) -> RunPolicy:
    """The run's policy that --checkpoint names; a missing or damaged file is a usage error."""
    import torch  # PyTorch (seconds): only for a command that loads a policy

    from prosthetic_grasp.experiments.training.checkpoint import CorruptCheckpointError
    from prosthetic_grasp.experiments.training.trained_policy import OutdatedPolicyError, load_run_policy

    torch.set_num_threads(1)  # the commands that load a run act on one observation at a time: more threads only wait
    try:
        return load_run_policy(args.run_dir, args.checkpoint)
    except (FileNotFoundError, CorruptCheckpointError, OutdatedPolicyError) as exc:
        raise UsageError(str(exc)) from None
