"""Checking user mappings against typed dataclasses: the one place config validation lives.

What it is: :func:`build_dataclass` turns a YAML mapping (plugin ``params``, behaviour
``params``, any typed section of a file) into a frozen dataclass instance, reporting unknown
keys with a "did you mean", missing required keys, and wrong types, each as an
:class:`InputError` with file, line and key path; :func:`did_you_mean`; and
:func:`describe_params` for ``ace-bt plugins``; :func:`kind_of` / :func:`expect_kind` (which of
the four formats a document is, by its top-level key: the one place for that fact) and
:func:`is_seed`. What it is not: the formats themselves (the
world, tree, dialogue and experiment loaders say which keys exist and call these helpers).
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from collections.abc import Iterable, Sequence
from typing import Any

from ace_bt.errors import InputError
from ace_bt.yamlio import line_of


def did_you_mean(word: str, options: Iterable[str]) -> str | None:
    """The closest option to ``word``, or None if nothing is close."""
    match = difflib.get_close_matches(str(word), [str(o) for o in options], n=1, cutoff=0.6)
    return match[0] if match else None


def type_name(tp: Any) -> str:
    """A short readable name for a type annotation (``tuple[str, ...]`` keeps its arguments:
    on Python 3.10 a parametrised builtin also passes ``isinstance(tp, type)``)."""
    if isinstance(tp, type) and typing.get_origin(tp) is None:
        return tp.__name__
    return str(tp).replace("typing.", "")


def check_type(value: Any, tp: Any) -> Any:
    """Return ``value`` converted to ``tp`` (int → float, list → tuple) or raise TypeError.

    Supports bool, int, float, str, None, Literal, unions/Optional, tuple[X, ...],
    tuple[X, Y], list[X], dict[str, X] and Any. bool is never accepted as a number.
    """
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if tp is type(None) or tp is None:
        if value is None:
            return None
        raise TypeError("expected null")
    if origin is typing.Literal:
        if any(value == a and type(value) is type(a) for a in args):
            return value
        raise TypeError(f"expected one of {', '.join(repr(a) for a in args)}")
    if origin in (typing.Union, types.UnionType):
        for option in args:
            try:
                return check_type(value, option)
            except TypeError:
                continue
        raise TypeError(f"expected {type_name(tp)}")
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise TypeError("expected true or false")
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise TypeError("expected an integer")
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise TypeError("expected a number")
    if tp is str:
        if isinstance(value, str):
            return value
        raise TypeError("expected a string")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise TypeError(f"expected a list ({type_name(tp)})")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_type(v, args[0]) for v in value)
        if len(value) != len(args):
            raise TypeError(f"expected a list of {len(args)} items")
        return tuple(check_type(v, a) for v, a in zip(value, args, strict=True))
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise TypeError("expected a list")
        return [check_type(v, args[0]) for v in value] if args else list(value)
    if origin is dict:
        if not isinstance(value, dict):
            raise TypeError("expected a mapping")
        return {check_type(k, args[0]): check_type(v, args[1]) for k, v in value.items()}
    if isinstance(tp, type) and isinstance(value, tp):
        return value
    raise TypeError(f"expected {type_name(tp)}")


def build_dataclass(
    cls: type,
    mapping: Any,
    *,
    file: str | None = None,
    where: str = "params",
    line: int | None = None,
) -> Any:
    """Build ``cls`` (a dataclass) from a user mapping, or raise InputError.

    Args:
        cls: the dataclass; fields without defaults are required.
        mapping: the user's mapping (a YamlMap keeps line numbers), or None for defaults.
        file: file name for errors (taken from a YamlMap if not given).
        where: key path of the mapping for errors, e.g. ``params.rbpf_grid``.
        line: fallback line.

    Returns:
        The dataclass instance.
    """
    if mapping is None:
        mapping = {}
    file = file or getattr(mapping, "file", None)
    line = line_of(mapping) or line
    if not isinstance(mapping, dict):
        raise InputError("expected a mapping of parameters", file, line, where)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in mapping.items():
        key_line = line_of(mapping, key) or line
        if key not in fields:
            raise InputError(
                f"unknown parameter {key!r}",
                file,
                key_line,
                f"{where}.{key}",
                did_you_mean(key, fields),
            )
        try:
            kwargs[key] = check_type(value, hints[key])
        except TypeError as exc:
            raise InputError(
                f"wrong type: {exc}, got {value!r}", file, key_line, f"{where}.{key}"
            ) from None
    for name, f in fields.items():
        if (
            name not in kwargs
            and f.default is dataclasses.MISSING
            and (
                f.default_factory is dataclasses.MISSING  # type: ignore[misc]
            )
        ):
            raise InputError(f"missing required parameter {name!r}", file, line, where)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise InputError(f"invalid parameters: {exc}", file, line, where) from None


def describe_params(cls: type) -> list[tuple[str, str, Any]]:
    """(name, type, default) for every field of a parameter dataclass."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = "(required)"
        out.append((f.name, type_name(hints[f.name]), default))
    return out


def expect_keys(
    mapping: Any,
    *,
    required: Sequence[str] = (),
    optional: Sequence[str] = (),
    file: str | None = None,
    where: str = "",
) -> None:
    """Check a format section's keys: unknown ones (with did-you-mean) and missing ones."""
    file = file or getattr(mapping, "file", None)
    if not isinstance(mapping, dict):
        raise InputError("expected a mapping", file, line_of(mapping), where or None)
    allowed = [*required, *optional]
    for key in mapping:
        if key not in allowed:
            raise InputError(
                f"unknown key {key!r}",
                file,
                line_of(mapping, key),
                f"{where}.{key}" if where else str(key),
                did_you_mean(key, allowed),
            )
    for key in required:
        if key not in mapping:
            raise InputError(f"missing key {key!r}", file, line_of(mapping), where or None)


# ============================================================================= kinds ==

FILE_KINDS = (
    ("experiment", "experiment"),  # first: an experiment also names a world and a tree
    ("tree", "tree"),
    ("world", "world"),
    ("answers", "dialogue"),
)
"""(top-level key, kind): how a YAML document says which of the four formats it is."""


def kind_of(doc: Any) -> str | None:
    """Which format a parsed YAML document is (``tree``, ``world``, ``dialogue``,
    ``experiment``) by its top-level key; None when it names none of them."""
    if not isinstance(doc, dict):
        return None
    return next((kind for key, kind in FILE_KINDS if key in doc), None)


def _a(kind: str) -> str:
    return f"an {kind}" if kind[0] in "aeiou" else f"a {kind}"


class WrongKindError(InputError):
    """A file of another of the four formats than the one expected: printed as
    ``W is a world file, expected a tree`` (after the referring node's path, if any)."""

    def __str__(self) -> str:
        at = f"{self.where}: " if self.where else ""
        return f"{at}{self.file} {self.message}"


def kind_error(
    doc: Any, expected: str, file: str | None, where: str | None = None
) -> InputError | None:
    """The :class:`WrongKindError` when ``doc`` (read from ``file``) is another of the four
    formats than ``expected``; None when it is that format or none of them (its loader then
    reports the missing keys)."""
    kind = kind_of(doc)
    if kind is None or kind == expected:
        return None
    message = f"is {_a(kind)} file, expected {_a(expected)}"
    return WrongKindError(message, file or "this", line_of(doc) or 1, where)


def referred(error: InputError, file: str | None, line: int | None, where: str) -> InputError:
    """A :class:`WrongKindError` restated where the file is named (``exp.yaml:3: world:
    trees/course.yaml is a tree file, expected a world``); any other error unchanged."""
    if not isinstance(error, WrongKindError):
        return error
    return InputError(f"{error.file} {error.message}", file, line, where)


def expect_kind(doc: Any, expected: str, file: str | None) -> None:
    """Raise :func:`kind_error`'s error, if any."""
    err = kind_error(doc, expected, file)
    if err is not None:
        raise err


SEED_RULE = "a seed is an integer >= 0"
"""Seeds feed numpy's SeedSequence, which takes non-negative integers only."""


def is_seed(value: Any) -> bool:
    """Whether ``value`` can seed an episode or a generated world."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0
