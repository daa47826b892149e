"""``usdfracture bench``: every section's code resolves, and the cheap parts run. The sections
themselves take minutes (``bench --quick``: about 4 on 2 cores), so they are not run here."""
import ast
import importlib
import pkgutil

import numpy as np
import pytest

import usdfracture.bench
from usdfracture.bench.cli import SECTIONS

MODULES = sorted(m.name for m in pkgutil.iter_modules(usdfracture.bench.__path__))


@pytest.mark.parametrize("name", MODULES)
def test_every_name_a_bench_module_imports_exists(name):
    """Each ``from X import Y`` in a bench module, at the top or inside a function (where a renamed
    helper is found only when the section runs), names something X has."""
    module = importlib.import_module(f"usdfracture.bench.{name}")
    tree = ast.parse(open(module.__file__).read())
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.module == "__future__":
            continue
        target = importlib.import_module("." * node.level + (node.module or ""), "usdfracture.bench") \
            if node.level else _optional(node.module)
        if target is None:
            continue
        for alias in node.names:
            assert hasattr(target, alias.name) or _submodule(target, alias.name), \
                f"{name}.py line {node.lineno}: {node.module} has no {alias.name}"


def _optional(module):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError:  # an optional package (distributed, pyvoro) not installed here
        return None


def _submodule(package, name):
    try:
        importlib.import_module(f"{package.__name__}.{name}")
        return True
    except ModuleNotFoundError:
        return False


def test_every_section_has_a_module():
    assert {"speed" if s == "fracture" else s for s in SECTIONS} <= set(MODULES)


def test_direct_bodies_match_the_loaded_stage(tmp_path):
    """The loader bench's reference bodies, made from in-memory arrays, have the masses and inertia
    the fracture computed (the helper that failed `bench --quick` on import)."""
    pytest.importorskip("pybullet")
    import usdfracture as uf
    from usdfracture.bench.loader import direct_bodies
    from usdfracture.bullet.quiet import pybullet

    pb = pybullet()
    fr = uf.fracture(uf.Box(size=(1, 1, 1)), n=6, seed=1)
    client = pb.connect(pb.DIRECT)
    try:
        ids = direct_bodies(fr, client, density=2000.0)
        assert len(ids) == 6
        for i, body in enumerate(ids):
            info = pb.getDynamicsInfo(body, -1, physicsClientId=client)
            assert info[0] == pytest.approx(2000.0 * fr.volumes[i], rel=1e-9)
            moments = np.linalg.eigvalsh(fr.inertia_tensors[i] * 2000.0 / fr.density)
            assert sorted(info[2]) == pytest.approx(sorted(moments), rel=1e-6)
    finally:
        pb.disconnect(client)


def test_the_radial_energy_is_that_of_the_impulses_on_free_bodies():
    from usdfracture.bench.engines import radial_energy

    com = np.array([[0.5, 0, 0], [0, 2.0, 0], [0, 0, 0]])  # inside, outside the radius, at the centre
    assert radial_energy(com, np.array([2.0, 1.0, 1.0]), np.zeros(3), 10.0, 1.0) == pytest.approx(0.5 * 5.0 ** 2 / 2.0)
