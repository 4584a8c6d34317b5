"""One strict loader for every method's parameters.

A method declares its parameters once, as a frozen dataclass with typed
fields and their defaults (checks of ranges and choices in its
`__post_init__`), and builds it from the configuration's `params` mapping
with `load`. Unknown keys, values of the wrong type and values out of
range raise `ParamError` naming the key, so that a typo never falls back
to a default and the workflow can check every method's parameters before
any job runs (see docs/methods.md, "Methods").
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from collections.abc import Mapping
from typing import Any

# Keys the runner adds to a method's params (oracle inputs); not settings.
RUNNER_INPUTS = ("initial_poses",)
PER_DATASET = "per_dataset"
# YAML 1.1 reads some numbers with an exponent (1e-4, 1.5e4) as strings.
_YAML_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


class ParamError(ValueError):
    """A parameter that is unknown, of the wrong type or out of range;
    `key` is its dotted name inside the method's params."""

    def __init__(self, key: str, problem: str):
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}" if key else problem)


def join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix and key else prefix or key


def for_dataset(params: Mapping[str, Any] | None, dataset: str | None) -> dict[str, Any]:
    """A method's params with its `per_dataset: {<dataset>: {...}}` entries
    for `dataset` laid over the shared ones (and `per_dataset` removed)."""
    params = settings(params)
    per = params.pop(PER_DATASET, None) or {}
    if not isinstance(per, Mapping):
        raise ParamError(PER_DATASET, "must map dataset names to parameter overrides")
    override = per.get(dataset) if dataset is not None else None
    if override is None:
        return params
    assert dataset is not None  # no override without a dataset
    return params | settings(override, join(PER_DATASET, dataset))


def settings(params: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """`params` as a plain dict without the runner's inputs; anything but a
    mapping is an error."""
    if params is None:
        return {}
    if not isinstance(params, Mapping):
        raise ParamError(prefix, f"must be a mapping of parameter names to values, got {_show(params)}")
    return {k: v for k, v in params.items() if k not in RUNNER_INPUTS}


def load(cls, params: Mapping[str, Any] | None, prefix: str = ""):
    """An instance of the frozen dataclass `cls` from `params`: every key
    must be a field, every value of the field's type (ints are accepted as
    floats, nothing else is converted), nested dataclasses from nested
    mappings."""
    given = settings(params, prefix)
    hints = typing.get_type_hints(cls)
    known = [f.name for f in dataclasses.fields(cls) if f.init]
    for key in given:
        if key not in known:
            raise ParamError(join(prefix, key), f"unknown parameter (known: {', '.join(sorted(known))})")
    values = {k: coerce(hints[k], v, join(prefix, k)) for k, v in given.items()}
    return construct(cls, values, prefix)


def load_flat(cls, params: Mapping[str, Any] | None, rest: str, prefix: str = ""):
    """Like `load`, for a method whose params are flat: its own fields, and
    every other key a field of the dataclass in its field `rest` (e.g. the
    particle filter engine's parameters beside the method's own)."""
    given = settings(params, prefix)
    hints = typing.get_type_hints(cls)
    nested = hints[rest]
    own = [f.name for f in dataclasses.fields(cls) if f.init and f.name != rest]
    inner = [f.name for f in dataclasses.fields(nested) if f.init]
    for key in given:
        if key not in own and key not in inner:
            raise ParamError(join(prefix, key), f"unknown parameter (known: {', '.join(sorted(own + inner))})")
    values = {k: coerce(hints[k], v, join(prefix, k)) for k, v in given.items() if k in own}
    values[rest] = load(nested, {k: v for k, v in given.items() if k not in own}, prefix)
    return construct(cls, values, prefix)


def construct(cls, values: dict[str, Any], prefix: str = ""):
    """`cls(**values)`, with the errors of its checks named by key: a
    ParamError keeps its key, and a ValueError whose message starts with a
    field's name (the checks' convention, "particles must be >= 1") is
    attributed to that field."""
    try:
        return cls(**values)
    except ParamError as exc:
        raise ParamError(join(prefix, exc.key), exc.problem) from None
    except (ValueError, TypeError) as exc:
        text = str(exc)
        names = sorted((f.name for f in dataclasses.fields(cls)), key=len, reverse=True)
        name = next((n for n in names if text.startswith(n + " ")), None)
        if name is None:
            raise ParamError(prefix, text) from None
        raise ParamError(join(prefix, name), text[len(name) + 1 :]) from None


def coerce(hint, value, key: str):
    """`value` checked against the type `hint` (and returned, ints as floats
    where a float is declared, lists as tuples where a tuple is)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        others = [o for o in options if o is not type(None)]
        if len(others) == 1:
            return coerce(others[0], value, key)
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return coerce(option, value, key)
            except ParamError as exc:
                errors.append(exc.problem)
        raise ParamError(key, " or ".join(errors) if len(errors) > 1 else errors[0])
    if origin is typing.Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ParamError(key, f"must be one of {', '.join(map(repr, choices))}, got {_show(value)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ParamError(key, f"must be true or false, got {_show(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(key, f"must be an integer, got {_show(value)}")
        return value
    if hint is float:
        if isinstance(value, str) and _YAML_FLOAT.match(value):
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(key, f"must be a number, got {_show(value)}")
        if math.isnan(value):
            raise ParamError(key, "must be a number, got NaN")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ParamError(key, f"must be a string, got {_show(value)}")
        return value
    if hint is tuple or origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParamError(key, f"must be a list, got {_show(value)}")
        args = typing.get_args(hint)
        if not args:
            return tuple(coerce(float, v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(args[0], v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ParamError(key, f"must be a list of {len(args)} values, got {len(value)}")
        return tuple(coerce(a, v, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if dataclasses.is_dataclass(hint):
        assert isinstance(hint, type)  # a type hint: the class, not an instance
        if isinstance(value, hint):
            return value
        return load(hint, value, key)
    raise TypeError(f"{key}: parameter type {hint!r} is not supported by the loader")


def _show(value) -> str:
    if isinstance(value, str):
        return f"the string {value!r}"
    if value is None:
        return "null"
    if isinstance(value, Mapping):
        return "a mapping"
    return repr(value)
