"""Command-line flags made from a dataclass whose fields are declared with `option()` (help and unit as metadata).

The standard library's argparse parses; this module reads each field's type annotation, default and help, so
a setting's flag, its `--help` line and how its text is read all come from its one declaration
(`env/options.py` for the environment, `experiments/training/config.py` for learning).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Iterable
from typing import Any

from prosthetic_grasp.env.settings import declared_kinds, help_text


def parse_bool(text: str) -> bool:
    """true/false, yes/no, on/off or 1/0."""
    lowered = text.lower()
    if lowered in ("1", "true", "yes", "on"):
        return True
    if lowered in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def parse_range(text: str) -> tuple[float, float]:
    """LOW,HIGH as two floats."""
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH, got {text!r}") from None
    return low, high


READERS: dict[str, Callable[[str], Any]] = {"text": str, "bool": parse_bool, "whole": int, "number": float,
                                            "range": parse_range, "whole range": parse_range}  # fmt: skip
"""How a flag's text becomes a value of each kind of setting (settings.declared_kinds; a tuple of texts is no flag)."""


def flag_fields(cls: type) -> dict[str, Callable[[str], Any]]:
    """Each field of dataclass `cls` that is a flag (declared with `option()`), with how its text is read."""
    kinds = declared_kinds(cls)
    return {name: READERS[kind] for name, (kind, _) in kinds.items() if kind in READERS}


def flag_name(field: str) -> str:
    """obs_set -> --obs-set."""
    return "--" + field.replace("_", "-")


def add_flags(parser: argparse.ArgumentParser, cls: type, title: str, skip: Iterable[str] = ()) -> None:
    """One flag per field of `cls` in a group called `title`; a flag left out parses as None.

    `--help` shows each field's help, unit and default; a bool flag alone means true (`--twin-q`).
    """
    group = parser.add_argument_group(title)
    defaults = {f.name: f for f in dataclasses.fields(cls)}
    for name, reader in flag_fields(cls).items():
        if name in skip:
            continue
        f = defaults[name]
        default = f.default_factory() if callable(f.default_factory) else f.default
        text = help_text(f, default)
        metavar = "LOW,HIGH" if reader is parse_range else name.upper()
        if reader is parse_bool:
            group.add_argument(flag_name(name), type=reader, nargs="?", const=True, default=None, help=text)
        else:
            group.add_argument(flag_name(name), type=reader, default=None, metavar=metavar, help=text)


def given_values(args: argparse.Namespace, cls: type) -> dict[str, Any]:
    """The fields of `cls` whose flags were given."""
    return {name: getattr(args, name) for name in flag_fields(cls) if getattr(args, name, None) is not None}


def parse_setting(item: str, *classes: type) -> tuple[str, Any]:
    """`FIELD=VALUE` (`--set`) of a field of one of `classes`, read as that field's flag would be."""
    readers = {name: reader for cls in classes for name, reader in flag_fields(cls).items()}
    key, sep, text = item.partition("=")
    if not sep or key not in readers:
        owners = " or ".join(cls.__name__ for cls in classes)
        raise ValueError(f"--set {item!r}: expected FIELD=VALUE with FIELD a field of {owners} (--help lists them)")
    try:
        return key, readers[key](text)
    except (ValueError, argparse.ArgumentTypeError) as exc:
        raise ValueError(f"--set {item!r}: {exc}") from None
