"""Glued structures with closed-form statics (bars cut along their length: cantilevers, hanging
chains, beams on two supports, columns), built as a user would with ``build``, and how close a
simulation takes each bond to breaking: the mechanics benchmark's cases. Concrete: 2400 kg/m^3, g = 9.81 m/s^2."""
from __future__ import annotations

import os

import numpy as np

from ..bullet.supports import knife_edges, on_ground

RHO = 2400.0
G = 9.81


def box_stage(path: str, size, translate=(0.0, 0.0, 0.0)) -> str:
    """A stage with one Cube prim scaled to ``size`` (3,) m under /World (Z up, metres, kilograms)."""
    from pxr import Gf, Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    cube = UsdGeom.Cube.Define(stage, "/World/Cube")
    cube.CreateSizeAttr(1.0)
    cube.AddTranslateOp().Set(Gf.Vec3d(*translate))
    cube.AddScaleOp().Set(Gf.Vec3f(*map(float, size)))
    stage.Save()
    return path


def bar(folder: str, name: str, size, n: int, axis: int, **strengths) -> str:
    """A glued bar of ``size`` (3,) m centred at the origin, cut into n equal shards along ``axis``
    (sites on a line: the bonds are its cross-sections). Returns the stage path."""
    from ..build import build

    size = np.asarray(size, float)
    src = box_stage(os.path.join(folder, f"{name}.src.usda"), size)
    step = size[axis] / n
    sites = np.zeros((n, 3))
    sites[:, axis] = -size[axis] / 2 + step * (np.arange(n) + 0.5)
    out = os.path.join(folder, f"{name}.usdc")
    build(src, out=out, sites=sites, density=RHO, **strengths)
    return out


def hold(path: str, *shards: int) -> None:
    """Make the given shards of a built bar kinematic (held in place; static in the simulation)."""
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(path)
    for i in shards:
        UsdPhysics.RigidBodyAPI(stage.GetPrimAtPath(f"/World/Cube_fractured/Shard_{i:04d}")).CreateKinematicEnabledAttr(True)
    stage.Save()


def simulate(path: str, model: str, *, seconds: float = 0.5, setup=None, iterations: int = 50):
    """Run a built structure: (bond indices in the order they broke, the largest load over capacity
    any bond reached, ``stress.utilisation``)."""
    import warnings

    from ..bullet import load
    from ..bullet.simulate import Settings, configure, run

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a kinematic holder is simulated as static
        scene = load(path, glue_model=model)
    peak = [0.0]

    def watch(_):
        peak[0] = max([peak[0], *scene.glue.bond_utilisation().values()])

    with scene:
        settings = Settings(iterations=iterations)
        configure(scene, settings)
        if setup is not None:
            setup(scene)
        run(scene, seconds, settings, record=watch)
        return [int(p.rsplit("_", 1)[1]) for _, p in scene.glue.broken_log], peak[0]


def cases():
    """The closed-form cases: (name, build arguments, held shards, setup, critical tensile or
    compressive strength in Pa, the bond that breaks first, which strength it is)."""
    out = []
    for n in (10, 20):
        length, h = 2.0, 0.2
        out.append((f"cantilever {n}", dict(size=(length, h, h), n=n, axis=0), (0,), None,
                    3 * RHO * G * (length - length / n) ** 2 / h, (-length / 2 + length / n, 0, 0), "strength"))
        length, a = 2.0, 0.1
        out.append((f"hanging chain {n}", dict(size=(a, a, length), n=n, axis=2), (n - 1,), None,
                    RHO * G * (length - length / n), (0, 0, length / 2 - length / n), "strength"))
    length, b, h, span = 2.0, 0.2, 0.1, 1.7
    w = RHO * G * b * h
    o = (length - span) / 2
    out.append(("beam on two supports 20", dict(size=(length, b, h), n=20, axis=0), (), knife_edges(span, h),
                (w * span**2 / 8 - w * o**2 / 2) / (b * h**2 / 6), (0, 0, 0), "strength"))
    height, a = 4.0, 0.2
    out.append(("column 10", dict(size=(a, a, height), n=10, axis=2), (), on_ground,
                RHO * G * (height - height / 10), (0, 0, -height / 2 + height / 10), "compressive_strength"))
    return out
