"""The voro++ C++ anchor: a binary that times all cells of the sites in a file (voro++ built -O3
-march=native from its own sources by the project's shared ``tools/voropp/build.sh``).

Found through ``USDFRACTURE_VOROPP`` (the binary, or the build script), else the shared tools
folder beside the checkout (``../shared/tools/voropp/build.sh``); where neither is there the
benchmark says so and runs without it.
"""
from __future__ import annotations

import os
import subprocess
import tempfile

import numpy as np

ENV = "USDFRACTURE_VOROPP"


def _build_script_candidates() -> list:
    here = os.path.dirname(os.path.abspath(__file__))
    checkout = os.path.dirname(os.path.dirname(os.path.dirname(here)))  # <repo>/usdfracture/bench -> ..
    return [os.path.join(checkout, "shared", "tools", "voropp", "build.sh"),
            os.path.join(os.getcwd(), "..", "shared", "tools", "voropp", "build.sh")]


def anchor_binary() -> tuple[str | None, str]:
    """(path of the anchor binary or None, why not)."""
    given = os.environ.get(ENV)
    candidates = [given] if given else _build_script_candidates()
    for path in candidates:
        if not path or not os.path.exists(path):
            continue
        if not path.endswith(".sh"):
            return path, ""
        try:
            res = subprocess.run(["bash", path], capture_output=True, text=True, timeout=900, check=True)
        except (subprocess.SubprocessError, OSError) as e:
            return None, f"{path} failed ({e})"
        binary = res.stdout.strip().splitlines()[-1] if res.stdout.strip() else ""
        return (binary, "") if os.path.exists(binary) else (None, f"{path} printed no binary")
    return None, f"no build script found (set {ENV} to the voro++ anchor binary or its build.sh)"


def time_voropp(binary: str, sites: np.ndarray, repeat: int) -> tuple[float, float]:
    """(best seconds of ``repeat`` runs, volume sum) of all voro++ cells of ``sites`` (n, 3) in the
    unit cube."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "sites.f64")
        np.ascontiguousarray(sites, dtype=np.float64).tofile(path)
        out = subprocess.run([binary, path, str(repeat)], capture_output=True, text=True, check=True).stdout
    _, seconds, volume = out.split()[:3]
    return float(seconds), float(volume)
