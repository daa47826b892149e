"""PyBullet, imported without the "pybullet build time" banner its C code prints on stderr
(where the command line promises one clear line per error and nothing else)."""
from __future__ import annotations

import os
import sys

_module = None


def pybullet():
    """The ``pybullet`` module, imported once with file descriptor 2 silenced (an import error
    still raises as usual)."""
    global _module
    if _module is None:
        sys.stderr.flush()
        saved = os.dup(2)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 2)
                import pybullet as pb
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        _module = pb
    return _module
