"""Built assets read back from the file and simulated: verify passes, a drop scatters and settles."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pybullet")

import usdfracture as uf  # noqa: E402
from usdfracture.bullet.verify import verify  # noqa: E402

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


@pytest.mark.parametrize("n", [50, 200])
def test_built_cubes_pass_verify(tmp_path, n):
    """With the defaults (glued, the cluster model). 1 000 shards (12 s, most of it loading and the
    drop's split pieces) are verified by ``bench --only scale`` (``scale_verify.csv``)."""
    out = tmp_path / f"c{n}.usdc"
    uf.build(EXAMPLE, n, out=str(out), seed=1)
    report = verify(str(out))
    assert report["ok"], report
    checks = {c["name"]: c for c in report["checks"]}
    assert checks["bodies"]["value"] == n
    assert checks["initial interpenetration m"]["value"] < 1e-4
    assert checks["bonds broken standing"]["value"] == 0
    assert "friction 1, 10 solver iterations" in checks["standing drift m"]["note"]  # the fewest tried


def test_verify_cli_json_and_exit_code(tmp_path):
    out = tmp_path / "c.usda"
    uf.build(EXAMPLE, 20, out=str(out), seed=2)
    res = subprocess.run([sys.executable, "-m", "usdfracture", "verify", str(out), "--json"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads(res.stdout)["ok"] is True
    assert res.stderr == ""  # not even PyBullet's build banner


def test_verify_fails_on_overlapping_bodies(tmp_path):
    from physics_stages import body, ground, stage

    s = stage(tmp_path / "overlap.usda")
    ground(s)
    body(s, "/World/A", translate=(0, 0, 0.5))
    body(s, "/World/B", translate=(0.5, 0, 0.5))  # half inside A
    s.Save()
    res = subprocess.run([sys.executable, "-m", "usdfracture", "verify", str(tmp_path / "overlap.usda")],
                         capture_output=True, text=True)
    assert res.returncode == 1
    assert "FAIL initial interpenetration" in res.stdout


def test_simulate_bakes_a_shatter_that_settles_on_seed_4(tmp_path):
    from pxr import Usd, UsdGeom

    src = tmp_path / "c.usda"
    # loose shards scatter. The cells this was measured on: seeds 4 and 5 are still by 3 s on either
    # engine; on seed 3 a piece that came to rest on another slides off it at 3-4.5 s (README, stability)
    uf.build(EXAMPLE, 30, out=str(src), seed=4, glue=False)
    baked = tmp_path / "baked.usda"
    baked2 = tmp_path / "baked2.usda"
    args = [sys.executable, "-m", "usdfracture", "simulate", str(src), "-o", str(baked), "--seconds", "4",
            "--impact", "0,0,0.6", "--impact-velocity=-20,0,-2", "--impact-mass", "100", "-q"]  # 100 kg: a clear hit
    again = [str(baked2) if a == str(baked) else a for a in args]  # the same run, to compare the bytes
    runs = [subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for a in (args, again)]
    outputs = [run.communicate() for run in runs]  # side by side: independent processes
    assert [run.returncode for run in runs] == [0, 0], outputs
    stage = Usd.Stage.Open(str(baked))
    assert stage.GetTimeCodesPerSecond() == 60 and stage.GetEndTimeCode() == 240
    assert stage.GetRootLayer().subLayerPaths == ["c.usda"]
    shards = [p for p in stage.Traverse() if p.GetName().startswith("Shard_")]
    assert len(shards) == 30

    def world_points(t):
        """Each shard's stored points placed by its baked transform at time code t."""
        out = []
        for p in shards:
            xf = np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode(t)))
            pts = np.asarray(UsdGeom.Mesh(p).GetPointsAttr().Get(), float)
            out.append(pts @ xf[:3, :3] + xf[3, :3])
        return out

    start, late, end = world_points(0), world_points(210), world_points(240)
    moved = np.array([np.linalg.norm(e.mean(0) - s.mean(0)) for s, e in zip(start, end)])
    assert np.sum(moved > 0.05) >= 5  # the hit scattered pieces
    assert min(e[:, 2].min() for e in end) > -0.01  # nothing sank into or fell through the ground
    assert max(np.abs(e - l).max() for e, l in zip(end, late)) < 0.02  # and they settled
    assert baked.read_bytes() == baked2.read_bytes()  # same inputs, same bytes


def test_dropped_asset_of_seed_5_scatters_and_settles(tmp_path):
    """One measured trajectory (seed 5's cells, a 3e5 Pa glue, a 1 m drop), not a property of every
    seed: where the pieces come to rest within 4 s depends on how they land."""
    import pybullet as pb

    from usdfracture.bullet import load
    from usdfracture.bullet.materials import Material
    from usdfracture.bullet.simulate import Settings, add_ground, configure, lowest_point, run

    out = tmp_path / "c.usdc"
    uf.build(EXAMPLE, 30, out=str(out), seed=5, strength=3e5)  # a weak glue: the landing breaks it
    scene = load(str(out))
    settings = Settings(iterations=100)
    configure(scene, settings)
    add_ground(scene, lowest_point(scene) - 1.0, material=Material(0.5, 0.5, 0.0))  # a 1 m drop
    start = scene.com_positions()
    run(scene, 4.0, settings)
    end = scene.com_positions()
    spread = lambda p: np.ptp(p[:, :2], axis=0).max()  # noqa: E731  (horizontal extent of the pile)
    assert spread(end) > 1.2 * spread(start)  # it broke apart sideways
    assert np.all(end[:, 2] < start[:, 2])  # everything came down
    speeds = [np.linalg.norm(pb.getBaseVelocity(b.body_id, physicsClientId=scene.client)[0]) for b in scene.dynamic]
    assert max(speeds) < 0.05  # and came to rest
