"""The two Delaunay engines: the same tetrahedra and neighbours, and the same cells from each, on
the inputs where engines differ (random, co-spherical grids, duplicates, near-duplicates, mesh
sources); the engine is a parameter, resolved once and recorded (the command line's default comes from
USDFRACTURE_DELAUNAY)."""
import importlib.util
import os

import numpy as np
import pytest

import usdfracture as uf
from usdfracture.geometry import delaunay
from usdfracture.errors import InputError
from usdfracture.fracture import fracture
from usdfracture.geometry.voronoi import sentinels, cell_edges_closed, cell_volumes

needs_tetgen = pytest.mark.skipif(importlib.util.find_spec("tetgen") is None, reason="tetgen not installed")
BOX = uf.Box(center=(0.5, 0.5, 0.5))


def _points(n, seed=0):
    return np.vstack([np.random.default_rng(seed).random((n, 3)), sentinels(BOX)])


def _tet_set(simplices):
    return {tuple(r) for r in np.sort(simplices, axis=1).tolist()}


def _fracture_with(engine, sites, solid=BOX):
    return fracture(solid, sites=sites, engine=engine)


@needs_tetgen
@pytest.mark.parametrize("n", [1, 7, 300, 3000])
def test_engines_give_the_same_tetrahedra(n):
    points = _points(n, seed=n)
    q, t = delaunay.qhull(points), delaunay.triangulate(points, "tetgen")
    assert t.engine == "tetgen" and _tet_set(q.simplices) == _tet_set(t.simplices)


@pytest.mark.parametrize("n", [5, 400])
def test_neighbors_of_matches_qhull(n):
    """Independent of both: Qhull's own neighbour table, compared face by face."""
    q = delaunay.qhull(_points(n, seed=3))
    simplices = np.sort(q.simplices, axis=1)
    ours = delaunay.neighbors_of(simplices, n + 8)

    def across(simp, nbr):
        out = {}
        for i, (row, nb) in enumerate(zip(simp.tolist(), nbr.tolist())):
            for k in range(4):
                face = tuple(sorted(set(row) - {row[k]}))
                out[(tuple(sorted(row)), face)] = None if nb[k] < 0 else tuple(sorted(simp[nb[k]].tolist()))
        return out

    assert across(simplices, ours) == across(q.simplices, q.neighbors)


@needs_tetgen
@pytest.mark.parametrize("kind", ["random", "grid", "grid_on_faces", "clustered"])
def test_engines_give_the_same_cells(kind, monkeypatch):
    rng = np.random.default_rng(11)
    if kind == "random":
        sites = rng.random((2000, 3))
    elif kind == "grid":  # co-spherical: eight sites on every Voronoi vertex's sphere
        sites = (np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) / 6
    elif kind == "grid_on_faces":  # sites on the solid's faces and corners
        sites = np.stack(np.meshgrid(*[np.linspace(0, 1, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    else:
        sites = np.clip(0.5 + 0.02 * rng.standard_normal((1500, 3)), 0, 1)
    q = _fracture_with("qhull", sites)
    t = _fracture_with("tetgen", sites)
    vq, vt = cell_volumes(q.complex, sites), cell_volumes(t.complex, sites)
    np.testing.assert_allclose(vt, vq, rtol=1e-9, atol=1e-15)
    assert abs(vt.sum() - 1.0) < 1e-12
    assert cell_edges_closed(t.complex, np.arange(len(sites))).all()

    def neighbours(cx):
        c = np.sort(cx.face_cells, axis=1)
        return {tuple(r) for r in c[c[:, 0] >= 0].tolist()} | {tuple(r) for r in cx.face_cells[cx.face_cells[:, 1] < 0].tolist()}

    assert neighbours(t.complex) == neighbours(q.complex)


@needs_tetgen
def test_tetgen_is_deterministic(monkeypatch):
    sites = np.random.default_rng(5).random((3000, 3))
    a = _fracture_with("tetgen", sites).complex
    b = _fracture_with("tetgen", sites).complex
    for name in ("vertices", "face_offsets", "face_vertices", "face_cells"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


@needs_tetgen
def test_tetgen_duplicates_are_reported_by_index(monkeypatch):
    """TetGen merges duplicate points; Qhull then runs to name them."""
    sites = np.random.default_rng(2).random((50, 3))
    sites[17] = sites[4]
    with pytest.raises(InputError, match="site 4 with site 17|sites 4 and 17"):
        _fracture_with("tetgen", sites)
    sites[17] = sites[4] + 1e-13
    with pytest.raises(InputError, match="coincide|closer than"):
        _fracture_with("tetgen", sites)


@needs_tetgen
def test_engines_agree_on_a_mesh_source(monkeypatch):
    import trimesh

    mesh = trimesh.creation.torus(major_radius=1.0, minor_radius=0.4, major_sections=24, minor_sections=12)
    volumes = {}
    for engine in ("qhull", "tetgen"):
        fr = fracture(mesh, 12, seed=1, engine=engine)
        assert fr.delaunay == engine
        volumes[engine] = np.sort(fr.volumes)
    np.testing.assert_allclose(volumes["tetgen"], volumes["qhull"], rtol=1e-9)


def test_engine_choice(monkeypatch):
    assert delaunay.resolve_engine("qhull") == "qhull"
    assert delaunay.resolve_engine(" QHull ") == "qhull"
    with pytest.raises(InputError, match="Delaunay engine 'voro' is not one of auto, qhull, tetgen"):
        delaunay.resolve_engine("voro")
    with pytest.raises(InputError, match="Delaunay engine 'voro'"):
        fracture(BOX, 5, engine="voro")
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "tetgen" else real_find_spec(name, *a))
    assert delaunay.resolve_engine("auto") == "qhull"
    assert fracture(BOX, 5).delaunay == "qhull"
    with pytest.raises(InputError, match="usdfracture\\[tetgen\\]"):
        delaunay.resolve_engine("tetgen")


def test_the_environment_does_not_choose_the_engine_of_the_library(monkeypatch):
    """Only the command line reads USDFRACTURE_DELAUNAY: the library's engine is its argument."""
    monkeypatch.setenv("USDFRACTURE_DELAUNAY", "bogus")
    assert fracture(BOX, 5, engine="qhull").delaunay == "qhull"
    assert fracture(BOX, 5).delaunay == delaunay.resolve_engine("auto")


def test_build_records_the_engine(tmp_path):
    from usdfracture.batch import recorded_build

    src = tmp_path / "cube.usda"
    src.write_text(open(os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")).read())
    summary = uf.build(str(src), 5, out=str(tmp_path / "a.usdc"), engine="qhull")
    assert summary["delaunay"] == "qhull" and recorded_build(str(tmp_path / "a.usdc"))["delaunay"] == "qhull"
    with pytest.raises(InputError, match="Delaunay engine 'bogus'"):
        uf.build(str(src), 5, out=str(tmp_path / "b.usdc"), engine="bogus")
    assert not (tmp_path / "b.usdc").exists()


@needs_tetgen
def test_a_tetgen_fallback_is_recorded_as_the_engine_used(tmp_path, monkeypatch):
    """Where TetGen makes no mesh, the cells are Qhull's and the output says so (the inputs keep the
    engine asked for, so batch does not rebuild it every run)."""
    import tetgen

    from usdfracture.batch import recorded_build

    def no_mesh(*args, **kwargs):
        raise RuntimeError("no mesh")

    monkeypatch.setattr(tetgen, "TetGen", no_mesh)
    src = tmp_path / "cube.usda"
    src.write_text(open(os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")).read())
    summary = uf.build(str(src), 5, out=str(tmp_path / "a.usdc"), engine="tetgen")
    record = recorded_build(str(tmp_path / "a.usdc"))
    assert summary["delaunay"] == "qhull" and record["result"]["delaunay"] == "qhull"
    assert record["delaunay"] == "tetgen"


def test_the_command_line_takes_the_engine_from_its_option_or_the_environment(tmp_path):
    import subprocess
    import sys

    src = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")
    env = {k: v for k, v in os.environ.items() if k != "USDFRACTURE_DELAUNAY"}

    def run(*args, **extra):
        return subprocess.run([sys.executable, "-m", "usdfracture", "build", src, "-n", "4", "--json", *args],
                              capture_output=True, text=True, env={**env, **extra})

    import json

    done = run("-o", str(tmp_path / "a.usdc"), "--delaunay", "qhull", USDFRACTURE_DELAUNAY="bogus")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["delaunay"] == "qhull"
    done = run("-o", str(tmp_path / "u.usdc"), "--delaunay", "QHULL")  # as case-blind as the variable
    assert done.returncode == 0 and json.loads(done.stdout)["delaunay"] == "qhull", done.stderr
    done = run("-o", str(tmp_path / "b.usdc"), USDFRACTURE_DELAUNAY="qhull")
    assert done.returncode == 0 and json.loads(done.stdout)["delaunay"] == "qhull"
    done = run("-o", str(tmp_path / "c.usdc"), USDFRACTURE_DELAUNAY="voro")
    assert done.returncode == 2 and done.stderr.strip().endswith(
        "USDFRACTURE_DELAUNAY='voro' is not one of auto, qhull, tetgen") and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "c.usdc").exists()


def test_neighbors_of_agrees_with_qhull_and_on_both_key_paths():
    """Independent: Qhull's own neighbour table. Then the point-sort path used where face keys would
    overflow int64 (over ~1.6 million points) gives the same table."""
    q = delaunay.qhull(_points(300, seed=4))
    perm = np.argsort(q.simplices, axis=1)
    simplices = np.take_along_axis(q.simplices, perm, axis=1)
    expected = np.take_along_axis(q.neighbors, perm, axis=1)
    assert np.array_equal(delaunay.neighbors_of(simplices, 308), expected)
    assert np.array_equal(delaunay.neighbors_of(simplices, 3_000_000), expected)
