"""One line of a ``verify`` report, shared by the mass checks and both engines' physics checks."""
from __future__ import annotations


def check(name: str, value, limit, ok, note: str = "") -> dict:
    """A report row: what was measured (``value``), the limit it is held to (None: reported only),
    whether it passes, and a note on how it was measured."""
    return dict(name=name, value=value, limit=limit, ok=bool(ok), note=note)
