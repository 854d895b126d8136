"""Flags made from the settings' declarations: every field has one, with its help and default, read by its type;
and the command functions the thin command line calls work as a library."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from prosthetic_grasp.cli import build_parser, main
from prosthetic_grasp.cli.flags import add_flags, flag_name, given_values, parse_setting
from prosthetic_grasp.env.options import EnvOptions
from prosthetic_grasp.experiments.studies.experiment import ExperimentError, run_experiment
from prosthetic_grasp.experiments.training.config import TrainConfig


def _help(command: str) -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return " ".join(sub.choices[command].format_help().split())  # one line: argparse wraps help text


@pytest.mark.parametrize("settings", [TrainConfig, EnvOptions])
def test_train_help_shows_every_setting_with_its_help_and_default(settings):
    text = _help("train")
    for f in dataclasses.fields(settings):
        if f.name == "env":
            continue
        assert flag_name(f.name) in text, f.name
        assert " ".join(f.metadata["help"].split())[:40] in text, f.name
    assert "[default: 0.3]" in text and "[default: 'O0']" in text and "[default: 0.2,0.45]" in text


@pytest.mark.parametrize("command", ["rollout", "evaluate", "figure", "demos", "train", "distill", "solvable"])
def test_every_command_that_builds_an_environment_has_its_flags(command):
    text = _help(command)
    assert all(flag_name(f.name) in text for f in dataclasses.fields(EnvOptions))


def _parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_flags(parser, TrainConfig, "learning")
    add_flags(parser, EnvOptions, "environment")
    return parser.parse_args(argv)


def test_flags_are_read_by_the_fields_type():
    args = _parse("--twin-q", "--normalize-obs", "off", "--frames", "300", "--beta", "0.5", "--start-radius",
                  "0.2,0.4", "--obs-set", "O3")  # fmt: skip
    learning, env = given_values(args, TrainConfig), given_values(args, EnvOptions)
    assert learning == {"twin_q": True, "normalize_obs": False, "frames": 300, "beta": 0.5}
    assert env == {"start_radius": (0.2, 0.4), "obs_set": "O3"}
    assert given_values(_parse(), TrainConfig) == {} and given_values(_parse(), EnvOptions) == {}


@pytest.mark.parametrize("argv", [["--frames", "many"], ["--twin-q", "maybe"], ["--start-radius", "0.2"]])
def test_a_flag_that_cannot_be_read_is_one_line_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        main(["train", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag_name(argv[0][2:].replace("-", "_")) in err


def test_set_reads_a_value_as_its_flag_would():
    assert parse_setting("test_episodes=20", TrainConfig, EnvOptions) == ("test_episodes", 20)
    assert parse_setting("bf16=no", TrainConfig, EnvOptions) == ("bf16", False)
    assert parse_setting("grasp_height=0.09,0.11", TrainConfig, EnvOptions) == ("grasp_height", (0.09, 0.11))
    for bad, needle in (("lr", "FIELD=VALUE"), ("nonsense=1", "a field of TrainConfig or EnvOptions"),
                        ("hidden=wide", "invalid literal")):  # fmt: skip
        with pytest.raises(ValueError, match=needle):
            parse_setting(bad, TrainConfig, EnvOptions)


def test_run_experiment_refuses_a_bad_request_before_writing_anything(tmp_path):
    out = tmp_path / "sweep"
    for kwargs, needle in (({"engine": "spark"}, "unknown engine"), ({"base": {"lr": -1.0}}, "lr=-1.0"),
                           ({"base": {"beta": 0.5}, "name": "fig4b"}, "sets beta itself"),
                           ({"name": "fig9"}, "unknown experiment"),
                           ({"reuse": [tmp_path / "nowhere"]}, "no trials/ directory")):  # fmt: skip
        name = kwargs.pop("name", "fig4a")
        with pytest.raises(ExperimentError, match=needle):
            run_experiment(name, 1, out=out, **kwargs)
        assert not out.exists()


def test_the_console_script_exits_as_main_returns():
    """The tests call main() in-process (conftest.run_cli); the installed command is that function's exit code,
    with its one-line errors, in a process of its own."""
    script = Path(sys.executable).with_name("prosthetic-grasp")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "prosthetic_grasp.cli"]
    for args, code, needle in ((["train", "--beta", "1.5"], 2, "beta=1.5"), (["rollout", "--obs-set", "O7"], 2,
                               "unknown obs_set 'O7'"), (["--version"], 0, "prosthetic-grasp ")):  # fmt: skip
        proc = subprocess.run([*command, *args], capture_output=True, text=True, timeout=120)
        assert proc.returncode == code, proc.stderr[-2000:]
        assert needle in proc.stdout + proc.stderr and "Traceback" not in proc.stderr
        assert len((proc.stdout + proc.stderr).strip().splitlines()) == 1
