"""One way to declare a setting (env/settings.py): every declared field of the environment's options, the
randomization's families, the training config and the distillation's settings is checked from its metadata."""

from __future__ import annotations

import dataclasses

import pytest

from prosthetic_grasp.env.options import EnvOptionError, EnvOptions
from prosthetic_grasp.env.randomization import DomainRandomization
from prosthetic_grasp.env.settings import SettingError, declared_kinds, help_text
from prosthetic_grasp.experiments.training.config import ConfigError, TrainConfig, make_config
from prosthetic_grasp.experiments.training.distill_config import DistillConfig

WRONG = {"text": 3, "bool": "yes", "whole": 1.5, "number": "fast", "range": (1.0,), "whole range": (0.5, 1.0),
         "texts": ("no such thing",)}  # fmt: skip
"""A value of the wrong kind for each kind of setting."""


def _build(cls: type, name: str, value: object) -> None:
    if cls is TrainConfig:
        make_config(**{name: value})
    elif cls is DistillConfig:
        DistillConfig(**{name: value}).check()
    else:
        cls(**{name: value})


@pytest.mark.parametrize("cls", [EnvOptions, DomainRandomization, TrainConfig, DistillConfig])
def test_every_declared_setting_refuses_a_value_of_the_wrong_kind_in_one_line_naming_it(cls):
    kinds = declared_kinds(cls)
    assert len(kinds) >= 9
    for name, (kind, _) in kinds.items():
        with pytest.raises((SettingError, ConfigError)) as caught:
            _build(cls, name, WRONG[kind])
        message = str(caught.value)
        assert message.startswith((f"{name}=", f"unknown {name} ")) and "\n" not in message, (name, message)
        if isinstance(caught.value, EnvOptionError):
            assert caught.value.option == name


def test_bounds_and_choices_come_from_the_declaration():
    with pytest.raises(ConfigError, match=r"gamma=1.0 must be in \[0, 1\)"):
        make_config(gamma=1.0)
    with pytest.raises(ConfigError, match="gradient_steps=0 must be a whole number > 0"):
        make_config(gradient_steps=0)
    with pytest.raises(ConfigError, match="test_episodes=-1 must be a whole number >= 0"):
        make_config(test_episodes=-1)
    with pytest.raises(SettingError, match="lr=1.0 must be in"):
        DistillConfig(lr=1.0).check()
    with pytest.raises(SettingError, match="obs_delay=.* must be a .low, high. pair of whole numbers of control steps"):
        DomainRandomization(obs_delay=(0, 1.5))
    assert make_config(beta=1).beta == 1.0 and isinstance(make_config(hidden=64.0).hidden, int)  # canonical forms


def test_help_names_each_choice_and_the_unit_and_default():
    fields = {f.name: f for f in dataclasses.fields(TrainConfig)}
    collector = help_text(fields["collector"], "inline")  # its help explains each choice: not listed again
    assert "(one of" not in collector and collector.endswith("[default: 'inline']")
    obs_set = help_text({f.name: f for f in dataclasses.fields(EnvOptions)}["obs_set"], "O0")
    assert "(one of O0, O1, O2, O3, O4, O5, O6)" in obs_set
    stiffness = help_text({f.name: f for f in dataclasses.fields(EnvOptions)}["carry_stiffness"], 300.0)
    assert ", N/m [default: 300.0]" in stiffness


def test_a_config_records_its_presets_version_and_an_older_one_keeps_its_label():
    from prosthetic_grasp.experiments.training.config import PRESET_VERSIONS
    from prosthetic_grasp.experiments.training.run_dir import default_run_dir

    config = make_config("fast")
    assert config.preset == f"fast@{PRESET_VERSIONS['fast']}"
    saved = config.as_dict()
    assert TrainConfig.from_dict(saved).preset == config.preset
    assert TrainConfig.from_dict({**saved, "preset": "fast"}).preset == "fast"  # written before versions
    assert TrainConfig.from_dict({**saved, "preset": "fast@1"}).hidden == saved["hidden"]  # its fields say the rest
    with pytest.raises(ConfigError, match="fast has versions 1 to"):
        make_config("fast@99")
    assert default_run_dir(config).name.startswith("fast-O0-")


def test_an_earlier_preset_version_is_rebuilt_with_its_own_values():
    now, before = make_config("fast"), make_config("fast@3")
    assert now.residual and now.lr == 1e-4 and not before.residual and before.lr == 3e-4
    assert now.correction_weight == 1.0 and make_config("fast@4").correction_weight == 0.0
    assert before.preset == "fast@3" and make_config("fast@1").hidden == 256 and make_config("fast@2").hidden == 128
    assert make_config("human@1").residual is False and make_config("human@2").residual is True
    with pytest.raises(ConfigError, match="keeps the values of daily@2 and of earlier versions none"):
        make_config("daily@1")
