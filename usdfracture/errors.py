"""One exception hierarchy: the library raises, only the CLI prints and exits.

``InputError`` means the caller asked for something that cannot be done (exit code 2);
``FractureError`` means the work itself failed (exit code 1).
"""


class UsdFractureError(Exception):
    """Base of every error usdfracture raises on purpose."""

    exit_code = 1


class InputError(UsdFractureError, ValueError):
    """Bad input: a missing file, a prim that is not a solid, n < 1, sites outside the solid, ..."""

    exit_code = 2


class FractureError(UsdFractureError, RuntimeError):
    """The fracture or a check of its result failed (a defect, not a usage problem)."""

    exit_code = 1
