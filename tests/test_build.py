"""usdfracture build: stages that OpenUSD's validators, its physics parser and stagecheck accept."""
import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

import usdfracture as uf
from sources import cube_stage, mesh_stage, new_stage, prim_stage
from usdcheck import assert_stage_ok, corner_values, parsed_physics

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "cube.usda")


def digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def shard_prims(path):
    from pxr import Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.Open(str(path))
    return stage, [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and p.HasAPI(UsdPhysics.RigidBodyAPI)]


def world_volume(stage, prims):
    from pxr import Usd, UsdGeom

    from usdfracture.usd.info import polyhedron_volume

    total = 0.0
    for p in prims:
        m = UsdGeom.Mesh(p)
        xf = np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
        pts = np.asarray(m.GetPointsAttr().Get(), float) @ xf[:3, :3] + xf[3, :3]
        total += polyhedron_volume(pts, m.GetFaceVertexCountsAttr().Get(), m.GetFaceVertexIndicesAttr().Get())
    return total


def test_example_cube(tmp_path):
    before = digest(EXAMPLE)
    out = tmp_path / "cube.fractured.usda"
    summary = uf.build(EXAMPLE, 50, out=str(out))
    assert digest(EXAMPLE) == before  # the source is never modified
    assert summary["shards"] == 50
    assert_stage_ok(str(out), 50)
    stage, prims = shard_prims(out)
    assert [p.GetName() for p in prims] == [f"Shard_{i:04d}" for i in range(50)]
    # density 2400 from the source's MassAPI, friction from its physics material binding
    from pxr import UsdPhysics, UsdShade

    mass = sum(UsdPhysics.MassAPI(p).GetMassAttr().Get() for p in prims)
    assert mass == pytest.approx(2400.0, rel=1e-6)
    mat, _ = UsdShade.MaterialBindingAPI(prims[0]).ComputeBoundMaterial("physics")
    assert UsdPhysics.MaterialAPI(mat.GetPrim()).GetStaticFrictionAttr().Get() == pytest.approx(0.7)
    # the source is deactivated in the fractured variant: no client renders or simulates it
    src = stage.GetPrimAtPath("/World/Cube")
    assert src and not src.IsActive()
    assert "/World/Cube" not in parsed_physics(str(out))[0]
    for key, value in (("defaultPrim", "World"), ("upAxis", "Z"), ("metersPerUnit", 1.0), ("kilogramsPerUnit", 1.0)):
        assert stage.GetRootLayer().pseudoRoot.GetInfo(key) == value


def test_sites_a_hair_off_a_lattice_build_and_say_they_were_snapped(tmp_path):
    """Given sites (parent frame) on a lattice jittered by 1e-7: the build snaps them, says how
    far (the summary, so --json, and a note on stderr), and writes a stage that passes."""
    t = (np.arange(6) + 0.5) / 6 - 0.5
    lattice = np.stack(np.meshgrid(t, t, t + 0.5, indexing="ij"), -1).reshape(-1, 3)
    sites = lattice + np.random.default_rng(0).uniform(-1e-7, 1e-7, lattice.shape)
    out = tmp_path / "jittered.usdc"
    summary = uf.build(EXAMPLE, None, sites=sites, out=str(out))
    assert 0 < summary["sites_moved"] < 2e-5
    assert_stage_ok(str(out), len(sites))
    assert uf.build(EXAMPLE, 20, out=str(tmp_path / "random.usdc"))["sites_moved"] == 0.0

    from usdfracture.cli import build_notes

    assert any("snapped" in line and f"{summary['sites_moved']:.3g}" in line for line in build_notes(summary))


def test_a_jittered_lattice_whose_cells_float32_cannot_store_is_snapped_and_built(tmp_path):
    """A 10^3 lattice jittered by 1e-6 (seed 1) cuts in float64, but one shard's features are finer
    than float32 stores: the sites are snapped and cut again, as the README says, not refused."""
    from usdfracture.usd.meshdata import unstorable_shards

    t = (np.arange(10) + 0.5) / 10 - 0.5
    lattice = np.stack(np.meshgrid(t, t, t + 0.5, indexing="ij"), -1).reshape(-1, 3)
    sites = lattice + np.random.default_rng(1).uniform(-1e-6, 1e-6, lattice.shape)
    fr = uf.fracture(uf.Box(size=(1, 1, 1), center=(0, 0, 0.5)), sites=sites)
    assert unstorable_shards(fr) == [] and 0 < fr.sites_moved < 2e-5
    out = tmp_path / "lattice.usdc"
    summary = uf.build(EXAMPLE, None, sites=sites, out=str(out))
    assert summary["shards"] == 1000 and 0 < summary["sites_moved"] < 2e-5
    assert summary["volume"] == pytest.approx(1.0, rel=1e-6)


def test_same_inputs_same_bytes(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()  # same names: the bonds sidecar is named after the output
    for ext in (".usda", ".usdc"):
        a, b = tmp_path / "a" / f"o{ext}", tmp_path / "b" / f"o{ext}"
        uf.build(EXAMPLE, 30, out=str(a), seed=4)
        uf.build(EXAMPLE, 30, out=str(b), seed=4)
        assert a.read_bytes() == b.read_bytes()
        assert str(tmp_path).encode() not in a.read_bytes()
        assert not _absolute_asset_paths(a), _absolute_asset_paths(a)


def test_variant_switches_intact_and_fractured(tmp_path):
    from pxr import Usd, UsdGeom

    out = tmp_path / "v.usda"
    uf.build(EXAMPLE, 10, out=str(out))
    stage = Usd.Stage.Open(str(out))
    vset = stage.GetPrimAtPath("/World").GetVariantSets().GetVariantSet("fracture")
    assert vset.GetVariantNames() == ["fractured", "intact"] and vset.GetVariantSelection() == "fractured"
    vset.SetVariantSelection("intact")
    assert not stage.GetPrimAtPath("/World/Cube_fractured").IsActive()
    assert UsdGeom.Imageable(stage.GetPrimAtPath("/World/Cube")).ComputeVisibility() == UsdGeom.Tokens.inherited
    bodies, _ = parsed_physics_of_stage(stage)
    assert bodies == ["/World/Cube"]


def parsed_physics_of_stage(stage):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "flat.usda")
        stage.Export(path)
        return parsed_physics(path)


@pytest.mark.parametrize(
    "name, kw",
    [
        ("rotated_scaled", dict(size=2.0, translate=(1, 2, 3), rotate_xyz=(30, 45, 10), scale=(1, 0.5, 3))),
        ("centimetres", dict(size=50.0, mpu=0.01)),
        ("y_up", dict(size=1.0, up="Y", rotate_xyz=(0, 20, 0))),
        ("z_up_kg_grams", dict(size=1.0, kpu=0.001)),
    ],
)
def test_cube_sources(tmp_path, name, kw):
    src = cube_stage(tmp_path / f"{name}.usda", **kw)
    out = tmp_path / f"{name}.fractured.usdc"
    uf.build(str(src), 40, out=str(out), seed=1)
    assert_stage_ok(str(out), 40)
    stage, prims = shard_prims(out)
    size = kw["size"]
    volume = size**3 * np.prod(kw.get("scale", (1, 1, 1)))
    assert world_volume(stage, prims) == pytest.approx(volume, rel=1e-6)
    # no rigid body inherits a non-uniform scale: shards carry no transform of their own
    from pxr import Usd, UsdGeom

    for p in prims[:5]:
        xf = np.array(UsdGeom.Xformable(p).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))[:3, :3]
        assert np.allclose(xf @ xf.T, np.eye(3) * (xf @ xf.T)[0, 0])
    # mass in stage units: 1000 kg/m^3 by default
    from pxr import UsdPhysics

    mpu, kpu = kw.get("mpu", 1.0), kw.get("kpu", 1.0)
    mass_kg = sum(UsdPhysics.MassAPI(p).GetMassAttr().Get() for p in prims) * kpu
    assert mass_kg == pytest.approx(1000.0 * volume * mpu**3, rel=1e-5)
    assert stage.GetRootLayer().pseudoRoot.GetInfo("upAxis") == kw.get("up", "Z")
    assert stage.GetRootLayer().pseudoRoot.GetInfo("metersPerUnit") == mpu


@pytest.mark.parametrize(
    "kind, attrs, volume",
    [
        ("Sphere", {"radius": 0.5}, 4 / 3 * np.pi * 0.125),
        ("Cylinder", {"radius": 0.3, "height": 1.2, "axis": "X"}, np.pi * 0.09 * 1.2),
        ("Cone", {"radius": 0.4, "height": 1.0, "axis": "Y"}, np.pi * 0.16 / 3),
        ("Capsule", {"radius": 0.25, "height": 0.5}, np.pi * 0.0625 * 0.5 + 4 / 3 * np.pi * 0.25**3),
    ],
)
def test_curved_primitives(tmp_path, kind, attrs, volume):
    src = prim_stage(tmp_path / f"{kind}.usda", kind, **attrs)
    coarse, fine = tmp_path / "coarse.usda", tmp_path / "fine.usda"
    uf.build(str(src), 30, out=str(coarse), resolution=16)
    summary = uf.build(str(src), 30, out=str(fine), resolution=64)
    # at 64 segments a sphere has 4000 face planes: it is cut by the mesh path, and a shard whose
    # float32 faces are not convex to 1e-6 of the size (a sliver) collides with its decomposition
    assert_stage_ok(str(fine), 30, convex=False)
    stage, prims = shard_prims(fine)
    got = world_volume(stage, prims)
    # the tessellation is inscribed: a little smaller, by less than area x chord error
    assert got < volume and (volume - got) / volume < 0.01
    assert summary["chord_error"] > 0
    stage_c, prims_c = shard_prims(coarse)
    assert world_volume(stage_c, prims_c) < got  # coarser is less accurate
    # the source surface shades with the primitive's own normals, cut faces flat
    checked = _check_normals(stage, prims, kind, attrs)
    assert checked["surface"] > 100 and checked["cut"] > 100


def _closed_form_normals(kind, attrs, p, face_normal):
    """(m, 3) the primitive's outward normals at points p (m, 3) of faces with normals face_normal
    (m, 3)."""
    axis = np.eye(3)["XYZ".index(attrs.get("axis", "Z"))]
    along, facing = p @ axis, face_normal @ axis
    with np.errstate(invalid="ignore", divide="ignore"):  # on the axis: a cap's, chosen below
        unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
        if kind == "Sphere":
            return unit(p)
        if kind == "Capsule":
            half = attrs["height"] / 2
            return unit(p - np.clip(along, -half, half)[:, None] * axis)
        r = unit(p - along[:, None] * axis)
        if kind == "Cylinder":
            return np.where((np.abs(facing) > 0.99)[:, None], np.sign(facing)[:, None] * axis, r)  # a cap, the side
        side = unit(r + attrs["radius"] / attrs["height"] * axis)  # the cone's side: rises by radius / height
        return np.where((facing < -0.99)[:, None], -axis, side)  # the base, the side


def _check_normals(stage, prims, kind, attrs):
    """Every corner of a surface face carries the closed-form normal at its point (float32), every
    corner of a cut face its face's normal. Returns how many corners were checked of each."""
    from pxr import UsdGeom, UsdShade

    checked = dict(surface=0, cut=0)
    for prim in prims:
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(), float)
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        normals = corner_values(prim, "normals")
        interior = stage.GetPrimAtPath(prim.GetPath().AppendChild("interior"))
        cut = np.zeros(len(counts), bool)
        if interior:
            cut[np.asarray(UsdGeom.Subset(interior).GetIndicesAttr().Get(), int)] = True
        else:  # a shard of one kind binds its material on the mesh
            targets = UsdShade.MaterialBindingAPI(prim).GetDirectBindingRel().GetTargets()
            cut[:] = any(str(t).endswith("/Interior") for t in targets)
        starts = np.r_[0, np.cumsum(counts)[:-1]]
        face = np.repeat(np.arange(len(counts)), counts)  # each corner's face
        p = pts[idx]
        nxt = np.arange(len(idx)) + 1
        nxt[starts + counts - 1] = starts
        area = 0.5 * np.add.reduceat(np.cross(p, p[nxt]), starts, axis=0)
        size = np.linalg.norm(area, axis=1)
        face_normal = (area / size[:, None])[face]
        on_cut = cut[face]
        # float32 points tilt a small face's plane: allow that rounding (atol, and assert_allclose's rtol)
        tol = (1e-5 + 1e-7 / np.sqrt(size))[face][on_cut, None] + 1e-7 * np.abs(face_normal[on_cut])
        assert np.all(np.abs(normals[on_cut] - face_normal[on_cut]) <= tol), prim.GetPath()
        expected = _closed_form_normals(kind, attrs, p[~on_cut], face_normal[~on_cut])
        assert np.all(np.abs(normals[~on_cut] - expected) <= 2e-5 + 1e-7 * np.abs(expected)), prim.GetPath()
        checked["cut"] += int(on_cut.sum())
        checked["surface"] += int((~on_cut).sum())
    return checked


def test_mesh_prim_and_mesh_files(tmp_path):
    ico = trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    src = mesh_stage(tmp_path / "ico.usda", ico)
    out = tmp_path / "ico.fractured.usda"
    uf.build(str(src), 25, out=str(out))
    assert_stage_ok(str(out), 25)
    for ext in (".stl", ".obj", ".ply", ".off", ".glb"):
        f = tmp_path / f"rock{ext}"
        ico.export(str(f))
        o = tmp_path / f"rock{ext}.usda"
        uf.build(str(f), 12, out=str(o))
        assert_stage_ok(str(o), 12)
        stage, prims = shard_prims(o)
        assert world_volume(stage, prims) == pytest.approx(ico.volume, rel=1e-5)


def test_flatten_and_usdz_are_self_contained(tmp_path):
    for name in ("flat.usda", "pack.usdz"):
        out = tmp_path / name
        uf.build(EXAMPLE, 20, out=str(out), flatten=name.endswith("usda"))
        moved = tmp_path / "elsewhere"
        moved.mkdir(exist_ok=True)
        target = moved / name
        os.replace(out, target)
        assert_stage_ok(str(target), 20)
        from pxr import Usd

        assert not Usd.Stage.Open(str(target)).GetRootLayer().subLayerPaths


def test_schema_registers_and_stage_opens_without_it(tmp_path):
    from pxr import Usd

    assert Usd.SchemaRegistry.GetSchemaKind("UsdFractureAPI") == Usd.SchemaKind.SingleApplyAPI
    out = tmp_path / "s.usda"
    uf.build(EXAMPLE, 8, out=str(out), seed=3)
    stage = Usd.Stage.Open(str(out))
    root = stage.GetPrimAtPath("/World/Cube_fractured")
    assert "UsdFractureAPI" in root.GetAppliedSchemas()
    code = (
        "from pxr import Usd, Usd as U; s = Usd.Stage.Open(%r); p = s.GetPrimAtPath('/World/Cube_fractured');"
        "print(p.GetAttribute('usdfracture:count').Get(), p.GetAttribute('usdfracture:seed').Get(),"
        "Usd.SchemaRegistry.GetSchemaKind('UsdFractureAPI'))" % str(out)
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split()[:2] == ["8", "3"]
    assert "Invalid" in res.stdout  # that process has no plugin, and still reads the values


def test_density_option_and_interior_material(tmp_path):
    from pxr import UsdPhysics, UsdShade

    out = tmp_path / "d.usda"
    uf.build(EXAMPLE, 10, out=str(out), density=500.0)
    stage, prims = shard_prims(out)
    assert sum(UsdPhysics.MassAPI(p).GetMassAttr().Get() for p in prims) == pytest.approx(500.0, rel=1e-6)
    interior = stage.GetPrimAtPath(prims[0].GetPath().AppendChild("interior"))
    mat, _ = UsdShade.MaterialBindingAPI(interior).ComputeBoundMaterial()
    assert mat.GetPath() == "/World/Cube_fractured/Looks/Interior"


def test_several_solids_need_a_prim(tmp_path):
    from pxr import UsdGeom

    stage = new_stage(tmp_path / "two.usda")
    UsdGeom.Cube.Define(stage, "/World/A")
    UsdGeom.Sphere.Define(stage, "/World/B")
    stage.Save()
    with pytest.raises(uf.InputError, match="/World/A, /World/B"):
        uf.build(str(tmp_path / "two.usda"), 5, out=str(tmp_path / "o.usda"))
    uf.build(str(tmp_path / "two.usda"), 5, out=str(tmp_path / "o.usda"), prim="/World/B")
    assert_stage_ok(str(tmp_path / "o.usda"), 5)


def test_open_and_inconsistently_wound_meshes_are_refused(tmp_path):
    flipped = trimesh.creation.icosphere(subdivisions=1)
    flipped.faces[:5] = flipped.faces[:5, ::-1]
    src = mesh_stage(tmp_path / "flipped.usda", flipped)
    with pytest.raises(uf.InputError, match="not consistently wound"):
        uf.build(str(src), 5, out=str(tmp_path / "o.usda"))
    open_box = trimesh.creation.box()
    open_box.faces = open_box.faces[:-2]
    src = mesh_stage(tmp_path / "open.usda", open_box)
    with pytest.raises(uf.InputError, match="not closed"):
        uf.build(str(src), 5, out=str(tmp_path / "o.usda"))
    assert not (tmp_path / "o.usda").exists()


def test_smooth_mesh_keeps_its_shading_and_cut_faces_are_flat(tmp_path):
    from pxr import Usd, UsdGeom

    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    src = mesh_stage(tmp_path / "smooth.usda", ball, subdivision="catmullClark")  # USD's fallback
    out = tmp_path / "smooth.fractured.usda"
    uf.build(str(src), 40, out=str(out))
    assert_stage_ok(str(out), 40)
    stage = Usd.Stage.Open(str(out))
    worst_surface, worst_cut = 0.0, 0.0
    for prim in stage.Traverse():
        if not prim.GetName().startswith("Shard_"):
            continue
        mesh = UsdGeom.Mesh(prim)
        pts = np.asarray(mesh.GetPointsAttr().Get(), float)
        idx = np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get())
        normals = corner_values(prim, "normals")
        surface = set(range(len(counts)))  # the faces outside the interior subset, bound to the mesh's
        sub = stage.GetPrimAtPath(prim.GetPath().AppendChild("interior"))
        if sub:
            surface -= set(UsdGeom.Subset(sub).GetIndicesAttr().Get())
        elif not np.all(np.abs(np.linalg.norm(pts, axis=1) - 0.5) < 1e-3):
            surface = set()
        k = 0
        for f, c in enumerate(counts):
            p, n = pts[idx[k : k + c]], normals[k : k + c]
            if f in surface:  # smooth: the vertex normals of the sphere, about radial
                radial = p / np.linalg.norm(p, axis=1)[:, None]
                worst_surface = max(worst_surface, float(np.degrees(np.arccos(np.clip((radial * n).sum(1), -1, 1))).max()))
            else:  # flat: every corner has the face's own normal
                worst_cut = max(worst_cut, float(np.abs(n - n[0]).max()))
            k += c
    assert worst_surface < 3.0 and worst_cut < 1e-6


def _absolute_asset_paths(path) -> list:
    """The absolute paths a layer refers to (sublayers, references, asset values)."""
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(path))
    found = [p for p in layer.subLayerPaths if p.startswith("/")]
    found += [str(p) for p in layer.GetExternalReferences() if str(p).startswith("/")]
    return found


@pytest.mark.parametrize("kw", [dict(n=1), dict(n=None, sites=[[0.1, -0.2, 0.7]]), dict(n=None, sites=[0.1, -0.2, 0.7]),
                                dict(n=6, min_volume=0.5), dict(n=1, flatten=True), dict(n=1, noise=0.2)],
                         ids=["n1", "one-site", "flat-site", "min-volume", "flatten", "noise"])
def test_a_glued_build_that_ends_with_one_shard_is_one_body_and_no_bonds(tmp_path, kw):
    """One shard is a valid asset: the whole cube as one body of the source's mass, no joints."""
    from pxr import Usd, UsdPhysics

    n = kw.pop("n")
    out = tmp_path / "one.usdc"
    summary = uf.build(EXAMPLE, n, out=str(out), glue=True, **kw)
    assert summary["shards"] == 1 and summary["bonds"] == 0
    stage = Usd.Stage.Open(str(out))
    bodies = [p for p in stage.Traverse() if p.HasAPI(UsdPhysics.RigidBodyAPI)]
    joints = [p for p in stage.Traverse() if p.IsA(UsdPhysics.Joint)]
    assert len(bodies) == 1 and joints == []
    assert UsdPhysics.MassAPI(bodies[0]).GetMassAttr().Get() == pytest.approx(2400.0, rel=1e-6)
    if not kw.get("noise"):
        assert_stage_ok(str(out), 1)


def _on_triangles(point, tris, tol=1e-6):
    """Whether ``point`` (3,) lies on one of the triangles (t, 3, 3), within ``tol``."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    d = np.einsum("ij,ij->i", point - a, n)
    q = point - d[:, None] * n
    inside = np.ones(len(tris), bool)
    for p0, p1 in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(p1 - p0, q - p0), n) >= -tol
    return bool(np.any(inside & (np.abs(d) < tol)))


def _materials_stage(path, mesh, groups):
    """A Mesh source whose faces are bound to materials M0, M1, ... by materialBind GeomSubsets
    (triangle t to M``groups[t]``), as DCCs export per-face materials."""
    from pxr import UsdGeom, UsdShade, Vt

    stage = new_stage(path)
    m = UsdGeom.Mesh.Define(stage, "/World/Rock")
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(mesh.vertices, np.float32)))
    m.CreateFaceVertexCountsAttr([3] * len(mesh.faces))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(mesh.faces, np.int32).reshape(-1)))
    m.CreateSubdivisionSchemeAttr("none")
    UsdShade.MaterialBindingAPI.Apply(m.GetPrim())
    for k in range(int(groups.max()) + 1):
        material = UsdShade.Material.Define(stage, f"/World/Looks/M{k}")
        faces = Vt.IntArray([int(i) for i in np.flatnonzero(groups == k)])
        subset = UsdGeom.Subset.CreateGeomSubset(m, f"part{k}", "face", faces, "materialBind", "partition")
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)
    stage.Save()
    return str(path)


@pytest.mark.parametrize("shape, kw", [("box", {}), ("box", {"noise": 0.2}), ("box", {"flatten": True}),
                                       ("l_block", {}), ("l_block", {"n": 1})],
                         ids=["box", "box-noise", "box-flatten", "l-block", "l-block-one-shard"])
def test_source_per_face_materials_stay_on_the_shards_surface_faces(tmp_path, shape, kw):
    """A box whose six sides are bound to M0..M5 (an L-block: its faces by their normal's
    direction): every surface face of every shard is in a subset bound to the material of the
    source face it lies on (found independently, by the face's centroid and normal); cut faces are
    Interior; the subsets of each shard are a partition of its faces; the stage passes."""
    from pxr import Usd, UsdGeom, UsdShade

    from sources import l_block_mesh

    mesh = trimesh.creation.box((1, 1, 1)) if shape == "box" else l_block_mesh()
    normals = np.asarray(mesh.face_normals)
    side = np.argmax(np.abs(normals), axis=1) * 2 + (normals.max(axis=1) > 0.5)  # 0..5: -x, +x, -y, ...
    src = _materials_stage(tmp_path / "src.usda", mesh, side)
    out = str(tmp_path / ("o.usda" if kw.get("flatten") else "o.usdc"))
    n = kw.pop("n", 12)
    uf.build(src, n, out=out, **kw)
    if not kw.get("noise"):
        assert_stage_ok(out, n, convex=shape == "box")
    stage = Usd.Stage.Open(out)
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and (p.GetName() == "render" or p.GetName().startswith("Shard_"))]
    assert len(meshes) == n
    seen = set()
    for prim in meshes:
        m = UsdGeom.Mesh(prim)
        pts = np.asarray(m.GetPointsAttr().Get(), float)
        counts = np.asarray(m.GetFaceVertexCountsAttr().Get())
        idx = np.asarray(m.GetFaceVertexIndicesAttr().Get())
        starts = np.r_[0, np.cumsum(counts)]
        owner = np.full(len(counts), "", dtype=object)
        for sub in UsdGeom.Subset.GetGeomSubsets(m, "face", "materialBind"):
            faces = np.asarray(sub.GetIndicesAttr().Get())
            assert not any(owner[faces]), f"{prim.GetPath()}: a face in two subsets"
            owner[faces] = str(UsdShade.MaterialBindingAPI(sub.GetPrim()).ComputeBoundMaterial()[0].GetPath())
        assert all(owner), f"{prim.GetPath()}: a face in no subset"
        xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
        for f in range(len(counts)):
            corners = pts[idx[starts[f]:starts[f + 1]]] @ xf[:3, :3] + xf[3, :3]
            normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
            centre = corners.mean(axis=0)
            on = _on_triangles(centre, np.asarray(mesh.triangles))
            if on and owner[f] != "/World/Rock_fractured/Looks/Interior":
                k = int(np.argmax(np.abs(normal)) * 2 + (normal[np.argmax(np.abs(normal))] > 0))
                assert owner[f] == f"/World/Looks/M{k}", (prim.GetPath(), f, owner[f], k)
                seen.add(k)
            elif not on:
                assert owner[f] == "/World/Rock_fractured/Looks/Interior"
    assert seen == set(range(6))


def test_a_distribution_name_given_as_sites_points_at_method(tmp_path):
    """The command line's old ``--sites clustered`` is ``method=`` in the API; ``sites=`` takes points."""
    with pytest.raises(uf.InputError, match="sites= takes \\(n, 3\\) points; a site distribution is method='clustered'"):
        uf.build(EXAMPLE, 20, sites="clustered", out=str(tmp_path / "x.usdc"))
    assert not (tmp_path / "x.usdc").exists()
