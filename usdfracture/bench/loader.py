"""Loader and step cost: ``bullet.load`` from the stage file against the same bodies made directly
from in-memory arrays, in the same run, and the step time of a resting pile."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

from ..bullet.quiet import pybullet


def direct_bodies(fr, client, *, margin: float = 0.001, density: float = 1000.0) -> list[int]:
    """The same bodies as the loader makes, straight from the fracture's arrays (no USD)."""
    pb = pybullet()
    from scipy.spatial.transform import Rotation

    from ..bullet.shapes import erode_hulls

    ids = []
    com, inertia = fr.centers_of_mass, fr.inertia_tensors * density / fr.density
    moments, axes = np.linalg.eigh(inertia)
    axes[np.linalg.det(axes) < 0, :, 2] *= -1
    for i, shard in enumerate(fr.shards):
        local = (shard.points - com[i]) @ axes[i]
        (shrunk,), m, _ = erode_hulls([local], margin)
        shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=shrunk.tolist(), physicsClientId=client)
        mass = float(fr.volumes[i] * density)
        body = pb.createMultiBody(mass, shape, basePosition=com[i].tolist(),
                                  baseOrientation=Rotation.from_matrix(axes[i]).as_quat().tolist(),
                                  useMaximalCoordinates=True, physicsClientId=client)
        pb.changeDynamics(body, -1, mass=mass, localInertiaDiagonal=moments[i].tolist(), linearDamping=0,
                          angularDamping=0, collisionMargin=m, physicsClientId=client)
        ids.append(body)
    return ids


def run_loader_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    pb = pybullet()

    from .. import build
    from ..bullet.loader import load
    from ..bullet.simulate import Settings, add_ground, configure, run
    from ..fracture import fracture
    from ..usd.source import load_source

    from .report import concrete_cube

    sizes = [50, 200] if quick else [50, 200, 1000]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        example = concrete_cube(tmp)
        for n in sizes:
            path = os.path.join(tmp, f"c{n}.usdc")
            build(example, n, out=path, seed=0, glue=False)  # the same loose bodies as direct_bodies
            fr = fracture(load_source(example).solid, n, seed=0)
            loads, directs, steps = [], [], []
            for _ in range(repeat):
                client = pb.connect(pb.DIRECT)
                t0 = time.perf_counter()
                direct_bodies(fr, client, density=2400.0)
                directs.append(time.perf_counter() - t0)
                pb.disconnect(client)
                client = pb.connect(pb.DIRECT)  # connecting is outside both timers
                t0 = time.perf_counter()
                scene = load(path, client)
                loads.append(time.perf_counter() - t0)
                settings = Settings(iterations=100)
                configure(scene, settings)
                add_ground(scene)
                t0 = time.perf_counter()
                run(scene, 0.25, settings)
                steps.append((time.perf_counter() - t0) / int(0.25 * settings.hz))
                pb.disconnect(client)
            row = dict(shards=n, load_s=statistics.median(loads), direct_s=statistics.median(directs),
                       load_over_direct=statistics.median(loads) / statistics.median(directs),
                       step_ms=1000 * statistics.median(steps), stage_bytes=os.path.getsize(path))
            rows.append(row)
            echo(f"shards={n:5d}  load {row['load_s']:.3f} s  direct {row['direct_s']:.3f} s  "
                 f"ratio {row['load_over_direct']:.2f}x  step {row['step_ms']:.2f} ms (100 iterations)  "
                 f"stage {row['stage_bytes'] / n:.0f} B/shard")
    from .report import write_csv

    write_csv(os.path.join(out_dir, "loader.csv"), rows)
    return rows
