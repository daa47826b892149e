"""The glass pattern (``method="glass"``): radial and concentric cracks through a pane, the pieces small
at the impact and growing outward, measured on the shards, not on the sites."""
import numpy as np
import pytest

import usdfracture as uf
from sources import cube_stage
from usdcheck import assert_stage_ok
from usdfracture.errors import InputError
from usdfracture.geometry.solids import Box


def _stats(fr, point, normal):
    """(volumes (n,), in-plane distance of each centroid from the point (n,), extent of each shard
    along the normal (n,))."""
    c = fr.centers_of_mass - point
    d = np.linalg.norm(c - (c @ normal)[:, None] * normal, axis=1)
    extent = np.array([np.ptp(s.points @ normal) for s in fr.shards])
    return fr.volumes, d, extent


@pytest.mark.parametrize("n, seed, tilt", [(60, 0, 0.0), (250, 3, 0.7)])
def test_pieces_cross_the_pane_and_grow_away_from_the_impact(n, seed, tilt):
    """A 1 x 0.8 x 0.01 m pane, level or tilted: every shard spans the pane's thickness (cracks go
    through it), and piece volume rises with the distance from the impact (rank correlation > 0.9;
    the nearest tenth of the pieces are on average under a tenth of the farthest tenth)."""
    from scipy.stats import spearmanr

    from scipy.spatial.transform import Rotation

    r = Rotation.from_rotvec(tilt * np.array([1.0, 0.5, 0.0]) / np.sqrt(1.25)).as_matrix()
    pane = Box([1.0, 0.8, 0.01], rotation=r if tilt else None)
    normal = r[:, 2]  # the box's thin axis (its frame's z, rotated)
    hit = r @ np.array([0.2, -0.1, 0.0])
    fr = uf.fracture(pane, n, seed=seed, method="glass", impact=hit)
    assert len(fr) == n
    volume, distance, extent = _stats(fr, hit, normal)
    assert abs(volume.sum() - pane.volume) < 1e-12 * pane.volume
    assert extent.min() > 0.999 * 0.01
    assert spearmanr(distance, volume)[0] > 0.9
    order = np.argsort(distance)
    tenth = max(1, n // 10)
    assert volume[order[:tenth]].mean() < 0.1 * volume[order[-tenth:]].mean()


def test_any_solid_breaks_round_its_own_mid_plane_and_the_same_seed_gives_the_same_cut():
    """Not only panes: a 0.4 x 0.4 x 0.3 block is cut round the plane normal to its thinnest axis."""
    block = Box([0.4, 0.4, 0.3])
    a = uf.fracture(block, 40, seed=5, method="glass")
    b = uf.fracture(block, 40, seed=5, method="glass")
    assert np.array_equal(a.sites, b.sites) and len(a) == 40
    assert np.ptp(a.sites[:, 2]) < 0.3 * 0.4  # the sites lie near the mid-plane z = 0
    assert abs(a.volumes.sum() - block.volume) < 1e-12


def test_a_glass_build_is_a_valid_asset_and_impact_needs_a_method_that_uses_it(tmp_path):
    src = cube_stage(str(tmp_path / "pane.usda"), scale=(1.0, 0.6, 0.01), rotate_xyz=(0, 25, 10))
    out = str(tmp_path / "pane.fractured.usdc")
    uf.build(src, 80, out=out, method="glass", impact=(0.0, 0.0, 0.0), material="glass")
    assert_stage_ok(out, 80)
    with pytest.raises(InputError, match="--impact needs --method impact or glass"):
        uf.build(src, 80, out=str(tmp_path / "x.usdc"), impact=(0.1, 0.0, 0.0))


@pytest.mark.parametrize("size, n", [((1.2, 0.8, 0.01), 1000), ((0.05, 1.0, 1.5), 200), ((1.0, 1.0, 0.2), 200)])
def test_pieces_span_the_thickness_where_the_rings_are_closer_than_the_pane_is_thick(size, n):
    """Near the impact the rings come closer than the pane is thick; the sites' offsets across it
    shrink with the square of their spacing there, so no two cells stack through the pane."""
    box = Box(size)
    axis = int(np.argmin(size))
    fr = uf.fracture(box, n, seed=0, method="glass")
    extent = np.array([np.ptp(s.points[:, axis]) for s in fr.shards])
    assert extent.min() > 0.999 * size[axis]


def test_a_manifest_row_breaks_its_pane_where_it_says(tmp_path):
    """``impact`` as a manifest column (three numbers), as ``--impact`` on the command line."""
    import json

    from pxr import Usd

    cube_stage(str(tmp_path / "pane.usda"), scale=(1.0, 0.6, 0.01))
    (tmp_path / "m.csv").write_text('source,n,method,impact\npane.usda,40,glass,"0.3,0.1,0"\n')
    uf.batch([str(tmp_path / "m.csv")], str(tmp_path / "out"), workers=0)
    stage = Usd.Stage.Open(str(tmp_path / "out" / "pane.fractured.usdc"))
    record = json.loads(stage.GetPrimAtPath("/World/Cube_fractured").GetAttribute("usdfracture:options").Get())
    assert record["impact"] == [0.3, 0.1, 0.0] and record["method"] == "glass"
