"""Glued bars with closed-form statics, built as a user would with ``uf.build`` from a box whose
sites lie on a line (the bonds are the bar's cross-sections), and run in PyBullet: the bond each
simulation breaks. Concrete: 2400 kg/m^3, g = 9.81 m/s^2."""
from __future__ import annotations

import os

import numpy as np

from sources import cube_stage

RHO = 2400.0
G = 9.81


def bar(folder, name: str, size, n: int, axis: int, **strengths) -> str:
    """A glued bar of ``size`` (3,) m centred at the origin, cut into n equal shards along ``axis``;
    strengths: ``uf.build``'s. Returns the stage path."""
    import usdfracture as uf

    size = np.asarray(size, float)
    src = cube_stage(os.path.join(str(folder), f"{name}.src.usda"), scale=tuple(size))
    step = size[axis] / n
    sites = np.zeros((n, 3))
    sites[:, axis] = -size[axis] / 2 + step * (np.arange(n) + 0.5)
    out = os.path.join(str(folder), f"{name}.usdc")
    uf.build(src, out=out, sites=sites, density=RHO, **strengths)
    return out


def hold(path: str, *shards: int) -> None:
    """Make the given shards of a built bar kinematic (held in place; static in the simulation)."""
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(path)
    for i in shards:
        UsdPhysics.RigidBodyAPI(stage.GetPrimAtPath(f"/World/Cube_fractured/Shard_{i:04d}")).CreateKinematicEnabledAttr(True)
    stage.Save()


def bond_at(path: str, point) -> int:
    """Index of the bond (row of the stage's bond table) whose centroid is nearest ``point`` (3,) m."""
    from pxr import Usd

    stage = Usd.Stage.Open(path)
    table = stage.GetPrimAtPath("/World/Cube_fractured/Bonds")
    centroid = np.array(table.GetAttribute("usdfracture:bonds:centroid").Get())
    return int(np.argmin(np.linalg.norm(centroid - np.asarray(point, float), axis=1)))


def broken_bonds(path: str, model: str, *, seconds: float = 0.5, setup=None, iterations: int = 50) -> list:
    """Bond indices (rows of the stage's bond table) in the order they broke in ``seconds`` s at
    240 Hz, the fixed joints simulated as ``model``; setup(scene) adds supports first."""
    import warnings

    from usdfracture.bullet import load
    from usdfracture.bullet.simulate import Settings, configure, run

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a kinematic holder is simulated as static
        scene = load(path, glue_model=model)
    with scene:
        settings = Settings(iterations=iterations)
        configure(scene, settings)
        if setup is not None:
            setup(scene)
        run(scene, seconds, settings)
        return [int(p.rsplit("_", 1)[1]) for _, p in scene.glue.broken_log]
