"""The CLI's error lines: one line each, whatever a file name or a value holds."""

from __future__ import annotations

import sys


def one_line(text: str) -> str:
    """``text`` with every non-printable character (a newline, a terminal escape) written as
    its Python escape, so that a message is one line and shows exactly what was given."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)


def say(prog: str, message: object) -> None:
    """Print ``prog: message`` to stderr as one line."""
    print(f"{prog}: {one_line(str(message))}", file=sys.stderr)
