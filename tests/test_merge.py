"""--min-volume: small pieces merged into a neighbour, the tiling kept exact."""
import os

import numpy as np
import pytest

import usdfracture as uf
from usdfracture.mechanics.merge import merge_groups, merge_small
from usdcheck import assert_stage_ok

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


def test_merge_groups_by_hand():
    # a row of four: 0 (tiny) touches 1 more than 3; 2 is big; 3 small but above the threshold
    volumes = np.array([0.01, 0.5, 1.0, 0.3])
    pairs = np.array([[0, 1], [0, 3], [1, 2], [2, 3]])
    area = np.array([0.2, 0.1, 1.0, 1.0])
    assert merge_groups(volumes, pairs, area, 0.2).tolist() == [0, 0, 1, 2]
    # a growing group keeps merging until it is big enough
    labels = merge_groups(np.array([0.1, 0.1, 0.1, 2.0]), np.array([[0, 1], [1, 2], [2, 3]]),
                          np.array([1.0, 1.0, 0.5]), 0.25)
    assert labels[0] == labels[1] == labels[2] and labels[3] != labels[0]


@pytest.fixture(scope="module")
def impact_fracture():
    return uf.fracture(uf.Box(), 200, seed=0, method="impact", impact=[0.5, 0.5, 0.5])


def test_merged_pieces_tile_exactly_and_none_is_small(impact_fracture):
    fr = impact_fracture
    m = merge_small(fr, 0.002)
    assert len(m) < len(fr)
    assert abs(m.volume - 1.0) < 1e-12
    isolated = [g for g in range(len(m)) if len(m.shards[g].neighbors) == 0]
    assert np.all(m.volumes[[g for g in range(len(m)) if g not in isolated]] >= 0.002 - 1e-15)
    for g in range(len(m)):
        members = m.members(g)
        assert m.volumes[g] == pytest.approx(fr.volumes[members].sum(), abs=1e-15)
        com = (fr.centers_of_mass[members] * fr.volumes[members, None]).sum(0) / fr.volumes[members].sum()
        assert np.allclose(m.centers_of_mass[g], com, atol=1e-12)
        s = m.shards[g]
        # faces between members are gone, faces to other groups and the surface remain
        assert np.all(np.isin(s.face_neighbors[s.face_neighbors >= 0], np.setdiff1d(np.arange(len(m)), [g])))
        if not m.convex[g]:
            assert len(m.collision_hulls(g)) == len(members)  # the convex cells: an exact decomposition
    ratio = m.volumes.max() / m.volumes.min()
    assert ratio < fr.volumes.max() / fr.volumes.min() / 100


def test_min_volume_zero_is_a_no_op_and_bad_values_are_refused(impact_fracture):
    assert merge_small(impact_fracture, 0.0) is impact_fracture
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(uf.InputError, match="--min-volume"):
            merge_small(impact_fracture, bad)


def test_merged_glued_stage_passes_stagecheck_and_verify(tmp_path):
    pytest.importorskip("pybullet")
    from usdfracture.bullet.verify import verify

    out = str(tmp_path / "merged.usda")
    summary = uf.build(EXAMPLE, 200, out=out, method="impact", impact=[0.5, 0.5, 1.0], min_volume=0.002)
    assert summary["shards"] < 200
    assert_stage_ok(out, summary["shards"], convex=False)
    report = verify(out)
    assert report["ok"], [c for c in report["checks"] if not c["ok"]]


def test_glued_impact_shards_with_a_mass_ratio_over_1e4_pass_verify_unmerged(tmp_path):
    """Where loose shards fail (the grams-light pieces of an impact pattern are squeezed out of a
    pile of kilogram neighbours), glue holds: inside an intact piece no contact meets a mass ratio.
    100 shards: one intact piece, a mass ratio of 5e4 (200 shards' bonds leave six intact pieces,
    whose pile verify took 25 s to stand)."""
    pytest.importorskip("pybullet")
    from usdfracture.bullet.verify import verify

    out = str(tmp_path / "impact.usdc")
    uf.build(EXAMPLE, 100, out=out, method="impact", impact=[0.5, 0.5, 1.0])
    from pxr import Usd, UsdPhysics

    stage = Usd.Stage.Open(out)
    masses = [UsdPhysics.MassAPI(p).GetMassAttr().Get() for p in stage.Traverse() if p.GetName().startswith("Shard_")]
    assert max(masses) / min(masses) > 1e4
    report = verify(out)
    checks = {c["name"]: c for c in report["checks"]}
    assert report["ok"], [c for c in report["checks"] if not c["ok"]]
    assert checks["bonds broken standing"]["value"] == 0
