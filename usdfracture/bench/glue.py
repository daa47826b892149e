"""Glue: time to find bonds, stage bytes per bond, and the step time of a glued asset resting on the
ground as fixed joints against the same shards as one compound body (the intact-cluster model)
(``glue.csv``, ``glue.png``)."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np


def run_glue_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from ..bonds import find_bonds
    from ..fracture import fracture
    from ..solids import Box
    from .report import write_csv

    rows = []
    for n in ([1000] if quick else [1000, 10000]):
        fr = fracture(Box(), n, seed=0)
        fr.volumes
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            bonds = find_bonds(fr)
            times.append(time.perf_counter() - t0)
        rows.append(dict(case="find bonds", shards=n, bonds=len(bonds), slivers=bonds.slivers,
                         seconds=statistics.median(times)))
        echo(f"find bonds, {n} shards: {len(bonds)} bonds ({bonds.slivers} sliver faces left unbonded) in "
             f"{rows[-1]['seconds']:.3f} s")
    rows += _bytes_per_bond(echo, quick)
    rows += _step_times(echo, quick)
    write_csv(os.path.join(out_dir, "glue.csv"), rows)
    _chart([r for r in rows if r["case"].startswith("step")], os.path.join(out_dir, "glue.png"))
    return rows


def _example() -> str:
    return os.path.join(os.path.dirname(__file__), "..", "..", "examples", "cube.usda")


def _bytes_per_bond(echo, quick) -> list[dict]:
    from ..build import build

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for ext in (".usdc", ".usda"):
            n = 200 if quick else 1000
            glued = build(_example(), n, out=os.path.join(tmp, f"g{ext}"))
            build(_example(), n, out=os.path.join(tmp, f"l{ext}"), glue=False)
            extra = os.path.getsize(os.path.join(tmp, f"g{ext}")) - os.path.getsize(os.path.join(tmp, f"l{ext}"))
            rows.append(dict(case=f"stage bytes per bond ({ext})", shards=n, bonds=glued["bonds"],
                             bytes_per_bond=extra / glued["bonds"],
                             bytes_per_shard=os.path.getsize(os.path.join(tmp, f"l{ext}")) / n))
            echo(f"{ext}: {n} shards, {glued['bonds']} bonds: {extra / glued['bonds']:.0f} bytes per bond "
                 f"({rows[-1]['bytes_per_shard']:.0f} per shard without glue)")
    return rows


def _step_times(echo, quick) -> list[dict]:
    """Median step time (100 steps at rest on the ground, 50 solver iterations) of the glued asset
    as fixed joints, and of its shards as one compound body."""
    from ..build import build
    from ..bullet import load
    from ..bullet.simulate import Settings, add_ground, configure

    rows = []
    settings = Settings(iterations=50)
    with tempfile.TemporaryDirectory() as tmp:
        for n in ([50, 200] if quick else [50, 200, 1000]):
            path = os.path.join(tmp, f"g{n}.usdc")
            build(_example(), n, out=path)
            scene = load(path)
            configure(scene, settings)
            add_ground(scene, restitution=0.0)
            joints = _median_step(lambda: scene.step(), 100)
            bonds = len(scene.glue.joints)
            mass = sum(b.mass for b in scene.dynamic)
            scene.disconnect()
            compound = _compound_step(path, mass, settings)
            rows.append(dict(case="step, fixed joints", shards=n, bonds=bonds, step_ms=joints * 1e3))
            rows.append(dict(case="step, one compound body", shards=n, bonds=bonds, step_ms=compound * 1e3))
            echo(f"{n} shards, {bonds} bonds: step {joints * 1e3:.2f} ms as joints, {compound * 1e3:.3f} ms as one "
                 f"compound body ({joints / compound:.0f}x)")
    return rows


def _median_step(step, count: int) -> float:
    times = []
    for _ in range(count):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _compound_step(path: str, mass: float, settings) -> float:
    """The intact-cluster model: every shard's hull (its stored points, world frame) as one child
    of a single compound body resting on a ground plane, in a PyBullet client of its own."""
    from pxr import Usd, UsdGeom

    from ..bullet.loader import _hull_compound, _shrink_all
    from ..bullet.quiet import pybullet

    pb = pybullet()
    stage = Usd.Stage.Open(path)
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    hulls = []
    for prim in stage.Traverse():
        if prim.GetName().startswith("Shard_") and prim.IsA(UsdGeom.Mesh):
            xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
            pts = np.array(UsdGeom.Mesh(prim).GetPointsAttr().Get(), float)
            hulls.append((pts @ xf[:3, :3] + xf[3, :3]) * mpu)
    hulls, _ = _shrink_all(hulls, 0.001)
    centre = np.mean(np.vstack(hulls), axis=0)
    client = pb.connect(pb.DIRECT)
    try:
        shape = _hull_compound(pb, [h - centre for h in hulls], client)
        pb.createMultiBody(mass, shape, basePosition=centre.tolist(), useMaximalCoordinates=True,
                           physicsClientId=client)
        pb.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client)
        pb.createMultiBody(0, plane, basePosition=[0, 0, min(h[:, 2].min() for h in hulls)], physicsClientId=client)
        pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / settings.hz, numSolverIterations=settings.iterations,
                                     physicsClientId=client)
        return _median_step(lambda: pb.stepSimulation(physicsClientId=client), 100)
    finally:
        pb.disconnect(client)


def _chart(rows, path):
    from .report import figure, save

    fig, ax = figure()
    for case, marker in (("step, fixed joints", "o-"), ("step, one compound body", "s--")):
        r = [x for x in rows if x["case"] == case]
        ax.plot([x["bonds"] for x in r], [x["step_ms"] for x in r], marker, label=case)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bonds (50, 200, 1000 shards of a 1 m cube)")
    ax.set_ylabel("step time at rest, 50 iterations (ms)")
    ax.set_title("What glue costs per step: joints against one compound body")
    save(fig, ax, path)
