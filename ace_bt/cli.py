"""The ``ace-bt`` command line (SPEC "CLI")."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``ace-bt`` console script."""
    print("ace-bt: not implemented yet", file=sys.stderr)
    return 2
