"""Grain (``grain_ratio``): shards stretched along a direction, as wood splits, measured on the shards;
still an exact tiling, of convex and non-convex solids."""
import numpy as np
import pytest
import trimesh

import usdfracture as uf
from sources import cube_stage, mesh_stage
from usdcheck import assert_stage_ok
from usdfracture.errors import InputError
from usdfracture.geometry.solids import Box


def _elongation(fr, direction) -> float:
    """Median over the shards of their extent along ``direction`` over their mean extent across it."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    w = np.cross(d, u)
    ratios = [np.ptp(s.points @ d) / (0.5 * (np.ptp(s.points @ u) + np.ptp(s.points @ w))) for s in fr.shards]
    return float(np.median(ratios))


@pytest.mark.parametrize("direction, ratio, seed", [((1, 0, 0), 4.0, 0), ((0.6, 0.8, 0.0), 3.0, 1), ((0, 0, 1), 0.5, 2)])
def test_shards_are_longer_along_the_grain_by_about_the_ratio(direction, ratio, seed):
    cube = Box([1.0, 1.0, 1.0])
    plain = _elongation(uf.fracture(cube, 300, seed=seed), direction)
    fr = uf.fracture(cube, 300, seed=seed, grain=direction, grain_ratio=ratio)
    assert len(fr) == 300 and abs(fr.volumes.sum() - 1.0) < 1e-12
    assert 0.75 * ratio < _elongation(fr, direction) / plain < 1.25 * ratio


def test_a_plank_takes_its_longest_axis_as_the_grain_and_a_mesh_solid_tiles():
    plank = Box([2.0, 0.4, 0.4])
    assert _elongation(uf.fracture(plank, 120, seed=3, grain_ratio=4.0), (1, 0, 0)) > \
        1.5 * _elongation(uf.fracture(plank, 120, seed=3), (1, 0, 0))
    ell = trimesh.creation.box([1.0, 0.4, 0.4]).union(trimesh.creation.box([0.4, 0.4, 1.0]))
    fr = uf.fracture(ell, 60, seed=1, grain=(1, 0, 0), grain_ratio=3.0)
    assert abs(fr.volumes.sum() - ell.volume) < 1e-9 * ell.volume


def test_a_grained_build_is_a_valid_asset_and_bad_grain_options_are_refused(tmp_path):
    src = cube_stage(str(tmp_path / "plank.usda"), scale=(2.0, 0.3, 0.1), rotate_xyz=(0, 0, 30))
    out = str(tmp_path / "plank.fractured.usdc")
    uf.build(src, 60, out=out, grain=(0.866, 0.5, 0.0), grain_ratio=5.0, material="wood")
    assert_stage_ok(out, 60)
    for bad, message in ((dict(grain=(1, 0, 0)), "--grain only applies"), (dict(grain_ratio=0.0), "--grain-ratio"),
                         (dict(grain=(0, 0, 0), grain_ratio=2.0), "not all 0")):
        with pytest.raises(InputError, match=message):
            uf.build(src, 60, out=str(tmp_path / "x.usdc"), **bad)
    l_mesh = trimesh.creation.box([1.0, 0.4, 0.4]).union(trimesh.creation.box([0.4, 0.4, 1.0]))
    ell = mesh_stage(str(tmp_path / "ell.usda"), l_mesh, name="Ell")
    summary = uf.build(ell, 40, out=str(tmp_path / "ell.fractured.usdc"), grain_ratio=3.0)
    assert_stage_ok(summary["out"], summary["shards"], convex=False)


def test_the_default_grain_is_the_solids_own_longest_axis_at_any_angle_and_is_recorded(tmp_path):
    """A 3 x 0.2 x 0.1 m plank turned 30 degrees about z: the grain is along (cos 30, sin 30, 0),
    not along the world axis nearest it, and the output records the direction used."""
    import json

    from pxr import Usd
    from scipy.spatial.transform import Rotation

    r = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    plank = Box([3.0, 0.2, 0.1], rotation=r)
    along = r[:, 0]
    fr = uf.fracture(plank, 100, seed=0, grain_ratio=10.0)
    np.testing.assert_allclose(np.abs(fr.grain), np.abs(along), atol=1e-9)
    assert _elongation(fr, along) > 3.0 * _elongation(uf.fracture(plank, 100, seed=0), along)
    src = cube_stage(str(tmp_path / "plank.usda"), scale=(3.0, 0.2, 0.1), rotate_xyz=(0, 0, 30))
    out = str(tmp_path / "plank.fractured.usdc")
    uf.build(src, 40, out=out, grain_ratio=4.0)
    stage = Usd.Stage.Open(out)
    record = json.loads(stage.GetPrimAtPath("/World/Cube_fractured").GetAttribute("usdfracture:options").Get())
    np.testing.assert_allclose(np.abs(record["result"]["grain"]), np.abs(along), atol=1e-9)
