"""The value checks of an environment file: every message names the file, the section and the key.

Shared by the section readers (``alcpso.task.environment``) and the robot fitting
(``alcpso.task.environment.robot_section``); ``field_value`` applies the rule a schema field declares in
its metadata (see ``alcpso.schema``).
"""

from __future__ import annotations

import math
from dataclasses import Field, fields
from typing import Any

from ...base.errors import InputError
from ...schema import MAX_COUNT, MAX_MAGNITUDE

# Keys an earlier release read, and why they are gone: a file written for it gets told what to do.
RETIRED = {("recommended", "large_rounds"): "the large-scale path now solves once, with no rounds of cuts"}


def check_keys(where: str, section: str, table: dict[str, Any], cls: type) -> None:
    """Every key of ``table`` is a field of ``cls``."""
    known = [f.name for f in fields(cls)]
    for key in table:
        if (section, key) in RETIRED:
            raise InputError(f"{where}: [{section}] {key} is no longer read ({RETIRED[section, key]}): delete it")
        if key not in known:
            raise InputError(f"{where}: [{section}] unknown key '{key}' (known: {', '.join(known)})")


def need(where: str, section: str, table: dict[str, Any], cls: type, optional: tuple[str, ...] = ()) -> None:
    """The keys of ``table`` are exactly the fields of ``cls`` (those of ``optional`` may be absent)."""
    check_keys(where, section, table, cls)
    for f in fields(cls):
        if f.name not in table and f.name not in optional:
            raise InputError(f"{where}: [{section}] missing key '{f.name}'")


def number(where: str, section: str, key: str, value: Any, *, positive: bool = False,
           nonnegative: bool = False) -> float:
    """A finite number within +-MAX_MAGNITUDE (a bool is not a number here)."""
    label = f"{where}: [{section}] {key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{label} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{label} must be finite, got {value}")
    if abs(value) > MAX_MAGNITUDE:
        raise InputError(f"{label} must be at most {MAX_MAGNITUDE:g} in magnitude, got {value:g}")
    if positive and value <= 0:
        raise InputError(f"{label} must be > 0, got {value:g}")
    if nonnegative and value < 0:
        raise InputError(f"{label} must be >= 0, got {value:g}")
    return value


def integer(where: str, section: str, key: str, value: Any, minimum: int) -> int:
    """A whole number in [minimum, MAX_COUNT]."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{where}: [{section}] {key} must be a whole number, got {value!r}")
    if value < minimum:
        raise InputError(f"{where}: [{section}] {key} must be >= {minimum}, got {value}")
    if value > MAX_COUNT:
        raise InputError(f"{where}: [{section}] {key} must be at most {MAX_COUNT}, got {value}")
    return value


def vector(where: str, section: str, key: str, value: Any, *, length: int | None = None,
           positive: bool = False, nonnegative: bool = False) -> tuple[float, ...]:
    """A non-empty list of numbers (of ``length`` values if given)."""
    if not isinstance(value, list) or not value:
        raise InputError(f"{where}: [{section}] {key} must be a non-empty list of numbers, got {value!r}")
    if length is not None and len(value) != length:
        raise InputError(f"{where}: [{section}] {key} needs {length} values, got {len(value)}")
    return tuple(number(where, section, f"{key}[{i}]", v, positive=positive, nonnegative=nonnegative)
                 for i, v in enumerate(value))


def field_value(where: str, section: str, f: Field, value: Any) -> Any:
    """``value`` checked by the type of the schema field ``f`` and the rule its metadata declares:
    whole numbers stay whole, the rest are finite numbers, lists of them, booleans or strings."""
    rules = f.metadata
    sign = rules.get("sign", "nonnegative" if f.type.startswith("tuple") else "positive")
    if f.type == "int":
        out = integer(where, section, f.name, value, minimum=rules.get("minimum", 1))
    elif f.type.startswith("tuple"):
        if rules.get("empty") and value == []:
            out = ()
        else:
            out = vector(where, section, f.name, value, positive=sign == "positive",
                         nonnegative=sign == "nonnegative")
    elif f.type == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{where}: [{section}] {f.name} must be true or false, got {value!r}")
        out = value
    elif f.type == "str":
        if not isinstance(value, str) or not value:
            raise InputError(f"{where}: [{section}] {f.name} must be a non-empty string, got {value!r}")
        choices = rules.get("choices")
        if choices is not None and value not in choices:
            said = rules.get("said", "one of " + ", ".join(choices))
            raise InputError(f"{where}: [{section}] {f.name} must be {said}, got {value!r}")
        out = value
    else:
        out = number(where, section, f.name, value, positive=sign == "positive",
                     nonnegative=sign == "nonnegative")
    if "rule" in rules:
        test, message = rules["rule"]
        if not test(out):
            raise InputError(f"{where}: [{section}] {f.name} " + message.format(value=out))
    return out


def variant(where: str, section: str, t: dict[str, Any], selector: str, default: str,
            variants: dict[str, tuple[str, ...]], optional: tuple[str, ...] = ()) -> str:
    """A section whose keys depend on one of them ([robot] model, [path] kind): check the choice, then
    that every key belongs to it and none it needs is missing; returns the choice."""
    choice = t.get(selector, default)
    if choice not in variants:
        raise InputError(f"{where}: [{section}] {selector} must be one of {', '.join(map(repr, variants))}, "
                         f"got {choice!r}")
    keys = variants[choice]
    for key in t:
        if key != selector and key not in keys:
            raise InputError(f"{where}: [{section}] unknown key '{key}' for {selector} = \"{choice}\" "
                             f"(known: {selector}, {', '.join(keys)})")
    for key in keys:
        if key not in t and key not in optional:
            raise InputError(f"{where}: [{section}] missing key '{key}' ({selector} = \"{choice}\")")
    return choice
