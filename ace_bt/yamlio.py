"""Safe YAML loading that remembers where every key and item came from.

What it is: :func:`load_yaml`, a ``yaml.SafeLoader`` variant whose mappings and sequences are
:class:`YamlMap` / :class:`YamlList` (plain ``dict`` / ``list`` subclasses) carrying the file
name and the 1-based line of each key and item, so validators can say ``file:line: key``.
Duplicate keys are an error (plain safe_load keeps the last silently). Strings are never
evaluated and no tag can name a Python object. What it is not: validation of any format
(worlds, trees, dialogues and experiments each validate their own keys).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ace_bt.errors import InputError


class YamlMap(dict):
    """A mapping from YAML; ``line`` is where it starts, ``key_lines[k]`` where key k is."""

    file: str | None = None
    line: int | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.key_lines: dict[Any, int] = {}

    def line_of(self, key: Any) -> int | None:
        """The line of ``key`` if present, else the mapping's own line."""
        return self.key_lines.get(key, self.line)


class YamlList(list):
    """A sequence from YAML; ``line`` is where it starts, ``item_lines[i]`` where item i is."""

    file: str | None = None
    line: int | None = None

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.item_lines: list[int] = []

    def line_of(self, index: int) -> int | None:
        """The line of item ``index`` if known, else the sequence's own line."""
        if 0 <= index < len(self.item_lines):
            return self.item_lines[index]
        return self.line


def line_of(container: Any, key: Any = None) -> int | None:
    """Line of ``key`` inside ``container`` (or of the container), None for plain objects."""
    if isinstance(container, (YamlMap, YamlList)):
        return container.line_of(key) if key is not None else container.line
    return None


class _Loader(yaml.SafeLoader):
    """SafeLoader building YamlMap/YamlList with positions."""

    source: str | None = None


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> YamlMap:
    loader.flatten_mapping(node)
    out = YamlMap()
    out.file = loader.source
    out.line = node.start_mark.line + 1
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise InputError(
                "a mapping key must be a plain value", loader.source, key_node.start_mark.line + 1
            ) from None
        if key in out:
            raise InputError(
                f"duplicate key {key!r}", loader.source, key_node.start_mark.line + 1, str(key)
            )
        out[key] = loader.construct_object(value_node, deep=True)
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader: _Loader, node: yaml.SequenceNode) -> YamlList:
    out = YamlList(loader.construct_object(child, deep=True) for child in node.value)
    out.file = loader.source
    out.line = node.start_mark.line + 1
    out.item_lines = [child.start_mark.line + 1 for child in node.value]
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def parse_yaml(text: str, source: str | None = None) -> Any:
    """Parse YAML text; errors become :class:`InputError` naming ``source`` and the line."""
    try:
        loader = _Loader(text)  # the reader rejects control characters here already
    except yaml.YAMLError as exc:
        raise InputError(f"YAML error: {exc}", source) from None
    loader.source = source
    try:
        return loader.get_single_data()
    except InputError:
        raise
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        problem = exc.problem or str(exc)
        raise InputError(f"YAML syntax error: {problem}", source, line) from None
    except yaml.YAMLError as exc:
        raise InputError(f"YAML error: {exc}", source) from None
    finally:
        loader.dispose()


def load_yaml(path: str | Path) -> Any:
    """Load one YAML file; a missing or unreadable file is an :class:`InputError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such file", str(p)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a file", str(p)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", str(p)) from None
    return parse_yaml(text, str(p))


def resolve_path(name: str, relative_to: str | Path | None) -> Path:
    """SPEC: paths inside a file resolve relative to the folder of the file naming them;
    absolute paths work as written."""
    p = Path(name).expanduser()
    if p.is_absolute() or relative_to is None:
        return p
    return Path(relative_to).parent / p
