"""Glue that breaks where mechanics says: closed-form statics of glued bars against both glue models.

Each asset is built by ``uf.build`` from a box with its sites on a line, so the bonds are the
cross-sections of a bar and the structure is statically determinate: the load on each bond is known
in closed form (concrete, 2400 kg/m^3, g = 9.81 m/s^2, 240 Hz, 50 solver iterations)."""
import numpy as np
import pytest

import usdfracture as uf
from sources import cube_stage

pytest.importorskip("pybullet")

from structures import G, RHO, bar, bond_at, broken_bonds, hold  # noqa: E402

from usdfracture.bullet.supports import knife_edges, on_ground  # noqa: E402

MODELS = ["cluster", "joints"]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("n", [10, 20])
def test_cantilever_breaks_at_its_root_at_the_closed_form_strength(tmp_path, model, n):
    """A 2 x 0.2 x 0.2 m bar held at one end shard: the root section carries the moment of the
    rest, M = w L'^2 / 2, and cracks when M c / I = 3 rho g L'^2 / h reaches the tensile strength."""
    length, h = 2.0, 0.2
    lever = length - length / n
    critical = 3 * RHO * G * lever**2 / h
    for factor, expect_root_only in ((0.9, True), (1.1, False)):
        path = bar(str(tmp_path), f"c{n}_{factor}", (length, h, h), n, 0, strength=factor * critical)
        hold(path, 0)
        broken = broken_bonds(path, model)
        root = bond_at(path, [-length / 2 + length / n, 0, 0])
        assert broken == ([root] if expect_root_only else []), (factor, broken)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("n", [10, 20])
def test_hanging_chain_loses_only_its_top_bond(tmp_path, model, n):
    """A 2 m chain of n shards hanging from its top shard: the top bond carries the weight of all
    the others, rho g A L'; at half that tensile strength the top bond goes, the rest falls free and
    no other bond breaks (though the next four were over their limit too)."""
    length, a = 2.0, 0.1
    critical = RHO * G * (length - length / n)  # tensile stress at the top bond
    path = bar(str(tmp_path), f"chain{n}", (a, a, length), n, 2, strength=0.5 * critical)
    hold(path, n - 1)
    assert broken_bonds(path, model) == [bond_at(path, [0, 0, length / 2 - length / n])]


@pytest.mark.parametrize("model, iterations, holds", [("cluster", 50, 1.02), ("joints", 200, 1.5)])
def test_beam_on_two_knife_edges_breaks_first_at_mid_span_and_holds_at_the_measured_overshoot(tmp_path, model, iterations, holds):
    """A 2 x 0.2 x 0.1 m beam of 20 shards on supports 1.7 m apart: the mid-span moment
    w S^2 / 8 - w o^2 / 2 (o the overhangs) cracks it there first. The cluster model carries statics
    from the first step (1.000x the closed form, measured), so 2 % over it holds. The joint model's
    beam is PyBullet's soft constraints: at 50 solver iterations it sags and its loads peak at 4.9x the
    closed form; at 200 at 1.375x (measured, combined stresses), so it is held at 1.5x here."""
    length, b, h, n = 2.0, 0.2, 0.1, 20
    span = 1.7
    o = (length - span) / 2
    w = RHO * G * b * h
    moment = w * span**2 / 8 - w * o**2 / 2
    critical = moment / (b * h**2 / 6)
    for factor in (0.9, holds):
        path = bar(str(tmp_path), f"beam{factor}", (length, b, h), n, 0, strength=factor * critical)
        mid = bond_at(path, [0, 0, 0])
        broken = broken_bonds(path, model, setup=knife_edges(span, h), iterations=iterations)
        if factor < 1:
            assert broken and broken[0] == mid, broken
        else:
            assert broken == [], broken


def test_a_ten_metre_cube_stands_under_its_own_weight_at_the_default_strengths(tmp_path):
    """Base stress rho g h = 235 kPa, in compression: it stands at the default strengths, and each
    bond carries what a face of a column under its own weight would, rho g (H - z) |n_z| A (the
    traction of the vertical stress on a face of normal n), however few contact points PyBullet
    reports under the base: the contacts are spread over the base's faces."""
    from pxr import Usd

    from usdfracture.bullet import load
    from usdfracture.bullet.materials import Material
    from usdfracture.bullet.simulate import Settings, add_ground, configure, run, set_friction

    size = 10.0
    src = cube_stage(tmp_path / "big.usda", size=size, translate=(0, 0, size / 2))
    out = str(tmp_path / "big.usdc")
    uf.build(str(src), 100, out=out, density=RHO, seed=3)
    with load(out) as scene:
        settings = Settings(iterations=50)
        configure(scene, settings)
        add_ground(scene, material=Material(1.0, 1.0, 0.0))
        set_friction(scene, 1.0)
        run(scene, 1.0, settings)
        assert scene.glue.broken_log == [] and len(scene.glue.pieces()) == 1
        loads = scene.glue.bond_loads()
    stage = Usd.Stage.Open(out)
    table = stage.GetPrimAtPath("/World/Cube_fractured/Bonds")
    get = lambda name: np.array(table.GetAttribute(f"usdfracture:bonds:{name}").Get())  # noqa: E731
    centroid, normal, area = get("centroid"), get("normal"), get("area")
    from pxr import UsdGeom

    to_world = np.array(UsdGeom.Xformable(stage.GetPrimAtPath("/World/Cube_fractured"))
                        .ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    height = centroid @ to_world[:3, :3] + to_world[3, :3]  # the table is in the fracture root's frame
    expected = RHO * G * (size - height[:, 2]) * np.abs(normal[:, 2]) * area
    carried = np.zeros(len(area))
    for path, load6 in loads.items():
        carried[int(path.rsplit("_", 1)[1])] = np.linalg.norm(load6[:3])
    loaded = expected > 0.2 * expected.max()
    ratio = carried[loaded] / expected[loaded]
    assert np.median(ratio) == pytest.approx(1.0, abs=0.2), np.median(ratio)
    assert ratio.max() <= 1.3, np.sort(ratio)[-5:]


@pytest.mark.parametrize("model", MODELS)
def test_a_column_crushes_at_its_base_when_its_weight_exceeds_the_compressive_strength(tmp_path, model):
    """A 0.2 x 0.2 x 4 m column of 10 shards standing on the ground: the base bond carries the
    weight of the 9 above it, rho g H' in compression, from the first step (it starts in contact:
    no landing, and its resting contacts carry statics, not the solver's first uneven share), so
    3 % under that strength crushes it at its base and 3 % over holds for the whole run."""
    height, a, n = 4.0, 0.2, 10
    stress = RHO * G * (height - height / n)
    for factor in (0.97, 1.03):
        path = bar(str(tmp_path), f"col{factor}", (a, a, height), n, 2, strength=1e6,
                   compressive_strength=factor * stress)
        broken = broken_bonds(path, model, setup=on_ground, seconds=1.0)
        if factor < 1:
            assert broken and broken[0] == bond_at(path, [0, 0, -height / 2 + height / n]), broken
        else:
            assert broken == []
