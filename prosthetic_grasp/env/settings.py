"""Declaring a setting once: `option()` keeps a dataclass field's help, unit and allowed values in its metadata, and
`check_settings` is the one checker that reads them. The environment's options (env/options.py), the randomization's
families (env/randomization.py), the training config and the distillation's settings are declared this way; each
class's own checks keep only the rules that involve several fields. The command line builds each flag and its help
from the same metadata (cli/flags.py: `help_text`)."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from functools import cache
from typing import Any


class SettingError(ValueError):
    """A setting that cannot work, in one line naming it, the value and what is allowed; `name` is the setting."""

    def __init__(self, message: str, name: str | None = None) -> None:
        super().__init__(message)
        self.name = name


def option(
    default: Any,
    help: str,
    *,
    unit: str = "",
    choices: tuple[str, ...] = (),
    bounds: tuple[float, float] | None = None,
    positive: bool = False,
    below_high: bool = False,
) -> Any:
    """A dataclass field with its help text, unit and allowed values in the metadata.

    Args:
        choices: the allowed texts (of a text, or of each item of a tuple of texts); "" among them: may be empty.
        bounds: allowed [low, high] of a number, or of both ends of a (low, high) range (high may be math.inf).
        positive: a finite number > 0 (with `bounds`, also within them).
        below_high: the number must be below bounds' high, not at it ([low, high)).
    """
    meta = {"help": help, "unit": unit, "choices": choices, "bounds": bounds, "positive": positive,
            "below_high": below_high}  # fmt: skip
    return dataclasses.field(default=default, metadata=meta)


KINDS: dict[Any, str] = {str: "text", bool: "bool", int: "whole", float: "number"}


@cache
def declared_kinds(cls: type) -> dict[str, tuple[str, bool]]:
    """(kind, may be None) of each field of dataclass `cls` declared with `option()`, read from its annotation:
    text, bool, whole, number, range (a (low, high) pair of numbers), whole range (of whole numbers, kept as floats)
    or texts (a tuple of texts)."""
    hints = typing.get_type_hints(cls)
    kinds = {}
    for f in dataclasses.fields(cls):
        if "help" not in f.metadata or "choices" not in f.metadata:
            continue
        annotation, optional = hints[f.name], False
        if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            annotation, optional = args[0], len(args) < len(typing.get_args(annotation))
        if typing.get_origin(annotation) is tuple:
            items = typing.get_args(annotation)
            kind = "texts" if items[-1] is Ellipsis else "whole range" if items[0] is int else "range"
        else:
            kind = KINDS[annotation]
        kinds[f.name] = (kind, optional)
    return kinds


def check_settings(obj: Any) -> None:
    """Check every declared field of dataclass instance `obj` and put it in its canonical form (lists joined into
    text, numbers as their kind, ranges as float pairs), frozen or not; SettingError names the first that fails."""
    kinds: dict[str, tuple[str, bool]] = declared_kinds(type(obj))  # type: ignore[arg-type]  # (a class hashes)
    for name, (kind, optional) in kinds.items():
        meta = obj.__dataclass_fields__[name].metadata
        object.__setattr__(obj, name, checked_value(name, getattr(obj, name), kind, optional, meta))


def _numbered_runs(choices: list[str]) -> list[str]:
    """Choices as a message lists them: a run of numbered ones (member:0, member:1, ...) as one, member:0-47."""
    shown: list[str] = []
    for c in choices:
        prefix, _, number = c.rpartition(":")
        if prefix and number.isdigit() and shown and shown[-1].startswith(f"{prefix}:"):
            shown[-1] = f"{shown[-1].split('-')[0]}-{number}"
        else:
            shown.append(c)
    return shown


def _unit(meta: Mapping[str, Any]) -> str:
    """A setting's unit as a message appends it (" N/m"; none for a factor, "x")."""
    return f" {meta['unit']}" if meta["unit"] and meta["unit"] != "x" else ""


def _number_rule(meta: Mapping[str, Any], whole: bool) -> str:
    """What a number within its bounds must be, in words: "a whole number >= 0", "in [0, 1)"."""
    unit = _unit(meta)
    kind = "a whole number" if whole else "a finite number"
    bounds = meta["bounds"]
    if bounds[1] == math.inf:
        return f"{kind} >= {bounds[0]:g}{unit}"
    return f"in [{bounds[0]:g}, {bounds[1]:g}{')' if meta['below_high'] else ']'}{unit}"


def checked_value(name: str, value: Any, kind: str, optional: bool, meta: Mapping[str, Any]) -> Any:
    """`value` of setting `name` in its canonical form, or SettingError."""
    if optional and (value is None or value == ""):
        return None
    choices = meta["choices"]
    if kind == "text":
        if value is None:
            value = ""
        elif isinstance(value, list | tuple):
            value = ",".join(str(v) for v in value)
        if not isinstance(value, str):
            raise SettingError(f"{name}={value!r} must be text", name)
        if choices and value not in choices:
            shown = ", ".join(_numbered_runs([c for c in choices if c]))
            shown += ", or leave it empty" if "" in choices else ""
            raise SettingError(f"unknown {name} {value!r}; choose one of {shown}", name)
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SettingError(f"{name}={value!r} must be true or false", name)
        return value
    if kind == "texts":
        items = (value,) if isinstance(value, str) else tuple(value) if isinstance(value, list | tuple) else None
        unknown = [v for v in items or () if v not in choices] if choices else []
        if not items or unknown:
            raise SettingError(f"{name}={value!r}: choose from {', '.join(choices)}", name)
        return items
    unit = _unit(meta)
    if kind in ("range", "whole range"):
        try:
            low, high = (float(v) for v in value)
        except (TypeError, ValueError):
            raise SettingError(f"{name}={value!r} must be a (low, high) pair", name) from None
        lo_limit, hi_limit = meta["bounds"]
        if not (math.isfinite(low) and math.isfinite(high)):
            raise SettingError(f"{name}={value!r} must be a (low, high) pair of finite numbers", name)
        if low > high:
            raise SettingError(f"{name}={value!r} must be a (low, high) pair: low {low:g} > high {high:g}", name)
        if low < lo_limit or high > hi_limit:
            raise SettingError(f"{name}=({low:g}, {high:g}) must lie within [{lo_limit:g}, {hi_limit:g}]{unit}", name)
        if kind == "whole range" and (low != int(low) or high != int(high)):
            of = f" of {meta['unit']}" if meta["unit"] else ""
            raise SettingError(f"{name}={value!r} must be a (low, high) pair of whole numbers{of}", name)
        return (low, high)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise SettingError(f"{name}={value!r} must be a number", name) from None
    whole = kind == "whole"
    if isinstance(value, bool) or not math.isfinite(number):
        raise SettingError(f"{name}={value!r} must be a finite number", name)
    if whole and number != int(number):
        raise SettingError(f"{name}={value!r} must be a whole number{unit}", name)
    bounds = meta["bounds"]
    if meta["positive"] and number <= 0:
        raise SettingError(f"{name}={value!r} must be {'a whole' if whole else 'a finite'} number > 0{unit}", name)
    if bounds and not (bounds[0] <= number and (number < bounds[1] if meta["below_high"] else number <= bounds[1])):
        raise SettingError(f"{name}={value!r} must be {_number_rule(meta, whole)}", name)
    return int(number) if whole else number


def help_text(f: dataclasses.Field, default: Any) -> str:
    """A field's --help line: its help, the choices its help does not name already, its unit and its default."""
    meta = f.metadata
    text = meta["help"]
    missing = [c for c in meta.get("choices", ()) if c and c not in text]
    if missing:
        text += f" (one of {', '.join(c for c in meta['choices'] if c)})"
    unit = f", {meta['unit']}" if meta.get("unit") else ""
    return f"{text}{unit} [default: {_shown(default)}]"


def _shown(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" if isinstance(v, float | int) else str(v) for v in value)
    return repr(value) if isinstance(value, str) else str(value)
