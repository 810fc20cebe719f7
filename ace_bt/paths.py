"""Where the shipped trees, worlds and experiments are.

What it is: :func:`data_dir`, :func:`default_file`, and :func:`folder_name`, which makes a
name from a user's file (an experiment, a variant, a world) safe to name an output folder.
In a wheel the folders ``trees/``, ``worlds/`` and ``experiments/`` are installed as
``ace_bt/data/<kind>/``; in a source checkout
(editable install) they are read where they are, beside ``ace_bt/``. What it is not: path
resolution inside files (that is :func:`ace_bt.yamlio.resolve_path`).
"""

from __future__ import annotations

import re
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
KINDS = ("trees", "worlds", "experiments")

DEFAULT_WORLD = "munich_mini.yaml"
DEFAULT_TREE = "ace_mission.yaml"
BASELINE_EXPERIMENT = "baseline.yaml"


def data_dir(kind: str) -> Path:
    """The folder holding the shipped files of ``kind`` (one of :data:`KINDS`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown data kind {kind!r}")
    installed = _PACKAGE / "data" / kind
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / kind


def default_file(kind: str, name: str) -> Path:
    """A shipped file by name, e.g. ``default_file("worlds", "tiny.yaml")``."""
    return data_dir(kind) / name


_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def folder_name(name: str) -> str:
    """``name`` as one safe path component: every run of characters other than letters,
    digits, ``.``, ``_`` and ``-`` becomes ``_``, and leading dots go, so that a name with
    ``/``, ``\\`` or ``..`` never writes outside the output folder it is put under."""
    safe = _UNSAFE.sub("_", str(name)).lstrip(".")
    return safe or "_"
