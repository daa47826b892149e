"""Material presets: a named material sets the density and the glue's strengths where none are given."""
import json

import pytest

import usdfracture as uf
from sources import cube_stage
from usdfracture.errors import InputError
from usdfracture.mechanics.presets import MATERIALS

ROOT = "/World/Cube_fractured"


def _read(path):
    """(density kg/m^3, (tensile, compressive, shear) Pa, recorded options) of a built unit cube."""
    from pxr import Usd

    stage = Usd.Stage.Open(path)
    root = stage.GetPrimAtPath(ROOT)
    table = stage.GetPrimAtPath(f"{ROOT}/Bonds")
    strengths = tuple(table.GetAttribute(f"usdfracture:bonds:{k}").Get()
                      for k in ("tensileStrength", "compressiveStrength", "shearStrength")) if table else None
    return (root.GetAttribute("usdfracture:density").Get(), strengths,
            json.loads(root.GetAttribute("usdfracture:options").Get()))


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_a_material_sets_density_and_strengths_and_is_recorded(tmp_path, name):
    src = cube_stage(str(tmp_path / "c.usda"))
    out = str(tmp_path / "c.fractured.usdc")
    summary = uf.build(src, 12, out=out, material=name)
    m = MATERIALS[name]
    density, strengths, record = _read(out)
    assert density == pytest.approx(m.density) and summary["mass"] == pytest.approx(m.density, rel=1e-6)
    assert strengths == pytest.approx((m.tensile, m.compressive, m.shear))
    assert record["material"] == name
    assert 0 < m.tensile <= m.compressive and m.source


def test_given_numbers_win_over_the_material(tmp_path):
    src = cube_stage(str(tmp_path / "c.usda"))
    out = str(tmp_path / "c.fractured.usdc")
    uf.build(src, 12, out=out, material="wood", density=500.0, strength=2e6)
    density, strengths, _ = _read(out)
    wood = MATERIALS["wood"]
    assert density == pytest.approx(500.0)
    scale = 2e6 / wood.tensile  # the preset's ratios kept
    assert strengths == pytest.approx((2e6, wood.compressive * scale, wood.shear * scale))
    uf.build(src, 12, out=out, material="wood", strength=2e6, shear_strength=1e6)
    assert _read(out)[1] == pytest.approx((2e6, wood.compressive * scale, 1e6))


def test_levels_scale_the_material_strengths(tmp_path):
    src = cube_stage(str(tmp_path / "c.usda"))
    out = str(tmp_path / "c.fractured.usdc")
    uf.build(src, 40, out=out, material="brick", levels=2, chunks=4, level_strength=(2e5, 2e6))
    from pxr import Usd

    stage = Usd.Stage.Open(out)
    table = stage.GetPrimAtPath(f"{ROOT}/Bonds")
    assert list(table.GetAttribute("usdfracture:bonds:levelTensileStrength").Get()) == [2e5, 2e6]
    assert table.GetAttribute("usdfracture:bonds:compressiveStrength").Get() == pytest.approx(20e6)


def test_an_unknown_material_is_refused_before_any_work(tmp_path):
    src = cube_stage(str(tmp_path / "c.usda"))
    out = tmp_path / "c.fractured.usdc"
    with pytest.raises(InputError, match="--material must be one of concrete, glass"):
        uf.build(src, 12, out=str(out), material="granite")
    assert not out.exists()
