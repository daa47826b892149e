"""Checks of written stages by OpenUSD's own code and by the shared contract checker."""
from __future__ import annotations

import os
import subprocess
import sys
import warnings

import pytest

STAGECHECK = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "tools", "stagecheck.py")
#: in CI (``CI=true``, set by .ci/run) the contract checker must be there: a wrong path fails, not skips
STAGECHECK_REQUIRED = os.environ.get("CI", "").lower() == "true"


def validator_errors(path):
    from pxr import Usd, UsdValidation

    stage = Usd.Stage.Open(path)
    reg = UsdValidation.ValidationRegistry()
    ctx = UsdValidation.ValidationContext(reg.GetOrLoadAllValidators())
    return [f"{e.GetIdentifier()}: {e.GetMessage()}" for e in ctx.Validate(stage)
            if e.GetType() == UsdValidation.ValidationErrorType.Error]


def parsed_physics(path):
    """(rigid body paths, {approximation: count}) as OpenUSD's physics parser reads them."""
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ret = UsdPhysics.LoadUsdPhysicsFromRange(stage, ["/"])
    bodies, approx = [], {}
    for kind, (paths, descs) in ret.items():
        name = str(kind).split(".")[-1]
        if name == "RigidBody":
            bodies = [str(p) for p, d in zip(paths, descs) if d.rigidBodyEnabled]
        elif name == "MeshShape":
            for d in descs:
                if d.collisionEnabled:
                    approx[d.approximation] = approx.get(d.approximation, 0) + 1
    return bodies, approx


def assert_stage_ok(path, n_shards, *, convex=True):
    """Zero validator errors, N enabled rigid bodies with N colliders (all convex hulls, or with
    ``convex=False`` hulls and convex decompositions), stagecheck passes."""
    assert validator_errors(path) == []
    bodies, approx = parsed_physics(path)
    assert len(bodies) == n_shards
    if convex:
        assert approx == {"convexHull": n_shards}
    else:
        assert set(approx) <= {"convexHull", "convexDecomposition"} and sum(approx.values()) == n_shards
    if stagecheck_available():
        code, output = stagecheck(path, "--shards", str(n_shards))
        assert code == 0, output


#: the contract checker's process: one interpreter (without usdfracture, so without its schema
#: plugin, as a user's tool reads the stage) that checks one stage per line of its input; starting
#: one per stage cost a second each (interpreter and pxr imports), a minute over the suite
_CHECKER = """
import contextlib, io, json, runpy, sys, traceback
tool = runpy.run_path(sys.argv[1])  # its functions; its __main__ guard does not run
for line in sys.stdin:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        try:
            code = tool["main"](json.loads(line))
        except SystemExit as e:
            code = e.code
        except Exception:
            code = 1
            traceback.print_exc()
    print(json.dumps([code, out.getvalue()]), flush=True)
"""
_checker = []


def stagecheck(*argv) -> tuple:
    """(exit code, what it printed) of ``stagecheck.py ARGV...``, run in the one checker process."""
    import json

    if not _checker or _checker[0].poll() is not None:
        import atexit

        proc = subprocess.Popen([sys.executable, "-c", _CHECKER, STAGECHECK], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        atexit.register(_close, proc)
        _checker[:] = [proc]
    proc = _checker[0]
    proc.stdin.write(json.dumps([str(a) for a in argv]) + "\n")
    proc.stdin.flush()
    answer = proc.stdout.readline()
    assert answer, f"the contract checker stopped (exit {proc.wait()})"
    return tuple(json.loads(answer))


def _close(proc) -> None:
    proc.stdin.close()
    proc.wait(timeout=30)


def stagecheck_available() -> bool:
    """Whether ../shared/tools/stagecheck.py is beside the clone (users clone the project alone);
    under ``CI=true`` its absence is a failure, not a skip."""
    if os.path.exists(STAGECHECK):
        return True
    if STAGECHECK_REQUIRED:
        pytest.fail(f"CI=true but the contract checker is missing: {os.path.abspath(STAGECHECK)}")
    return False


def corner_values(prim, name):
    """(m, k) float: a Mesh primvar's value at every face corner (m face-vertex slots), expanded
    from its interpolation and indices as a renderer reads it."""
    import numpy as np
    from pxr import UsdGeom

    mesh = UsdGeom.Mesh(prim)
    primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar(name)
    values = np.asarray(primvar.ComputeFlattened(), float)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
    interpolation = primvar.GetInterpolation()
    if interpolation == UsdGeom.Tokens.faceVarying:
        return values
    if interpolation == UsdGeom.Tokens.uniform:
        return np.repeat(values, counts, axis=0)
    if interpolation in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
        return values[indices]
    return np.broadcast_to(values.reshape(1, -1), (len(indices), values.size))
