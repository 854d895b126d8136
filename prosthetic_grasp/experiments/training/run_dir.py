"""A run directory: its lock, its default name, its saved config, which policy file `--checkpoint` means, what
`clean` keeps, and the errors a user gets about it.

No PyTorch: the command line builds its flags and checks a run from this without importing the learner.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import IO

from prosthetic_grasp.experiments.training.config import ConfigError, TrainConfig, preset_name

LOCK_NAME = "run.lock"  # held by the process training the directory


class RunInUseError(RuntimeError):
    """Another live process is training the same run directory."""


class RunDirError(ValueError):
    """A run directory that cannot be started or resumed, in one line saying why and what to do."""


CHECKPOINT_CHOICES = "final (policy.pt, the default), best (best_policy.pt) or a checkpoint file"
"""What `--checkpoint` of evaluate, figure and export accepts."""

KEEP: tuple[str, ...] = ("resumable", "policies")
"""What `clean` keeps of a run besides the policies, metrics and figures: the newest checkpoint, or nothing more."""


POLICY_FILES: dict[str, str] = {"final": "policy.pt", "best": "best_policy.pt"}
"""A run's named policies: the last one, and the one its tests chose (records/best_policy.py)."""


def run_policy_file(run_dir: str | Path, checkpoint: str = "final") -> Path:
    """The policy file of a run: "final" (policy.pt), "best" (best_policy.pt) or a path to a checkpoint file."""
    return Path(run_dir) / POLICY_FILES[checkpoint] if checkpoint in POLICY_FILES else Path(checkpoint)


def lock_run_dir(run_dir: Path, owner: str) -> IO[str]:
    """Take the run directory's lock (an advisory file lock the OS releases when the holder dies) and write
    `owner` into it; close the returned file to release it. RunInUseError when another process holds it."""
    run_dir.mkdir(parents=True, exist_ok=True)
    handle = open(run_dir / LOCK_NAME, "a+")  # noqa: SIM115 - held open while the lock is held
    try:
        import fcntl

        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except ImportError:  # no fcntl (Windows): said, not silent
        print(f"warning: this platform has no fcntl file locks: nothing stops a second process from training "
              f"{run_dir} at the same time", file=sys.stderr)  # fmt: skip
    except OSError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise RunInUseError(f"{run_dir} is being trained by {holder}; wait for it or stop it first") from None
    handle.seek(0)
    handle.truncate()
    handle.write(owner)
    handle.flush()
    return handle


def default_run_dir(config: TrainConfig) -> Path:
    """runs/<preset>-<obs_set>-beta<beta>-seed<seed>."""
    return Path("runs") / f"{preset_name(config.preset)}-{config.env.obs_set}-beta{config.beta:g}-seed{config.seed}"


def read_run_config(run_dir: Path, **budget: int | None) -> TrainConfig:
    """A run's saved config.json, validated, with a new budget (`episodes` or `frames`) if given."""
    config_file = run_dir / "config.json"
    if not config_file.is_file():
        raise RunDirError(f"{run_dir}: no config.json there; is it a run directory?")
    try:
        saved = json.loads(config_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{config_file} is not a readable JSON config ({exc}); the run cannot be resumed") from None
    if not isinstance(saved, dict):
        raise RunDirError(f"{config_file} must hold a JSON object; the run cannot be resumed")
    if budget.get("frames") is not None:
        saved["episodes"], saved["frames"] = None, budget["frames"]
    elif budget.get("episodes") is not None:
        saved["episodes"], saved["frames"] = budget["episodes"], None
    try:
        return TrainConfig.from_dict(saved)
    except (ConfigError, TypeError) as exc:
        raise RunDirError(f"{config_file}: {exc}") from None
