"""Source stages written with plain pxr calls, as a user's tool would write them."""
from __future__ import annotations

import numpy as np


def new_stage(path, *, up="Z", mpu=1.0, kpu=1.0):
    from pxr import Usd, UsdGeom, UsdPhysics

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up)
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    UsdPhysics.SetStageKilogramsPerUnit(stage, kpu)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    return stage


def cube_stage(path, *, size=1.0, translate=(0, 0, 0), rotate_xyz=(0, 0, 0), scale=(1, 1, 1), **kw):
    from pxr import Gf, UsdGeom

    stage = new_stage(path, **kw)
    cube = UsdGeom.Cube.Define(stage, "/World/Cube")
    cube.CreateSizeAttr(size)
    cube.AddTranslateOp().Set(Gf.Vec3d(*translate))
    cube.AddRotateXYZOp().Set(Gf.Vec3f(*rotate_xyz))
    cube.AddScaleOp().Set(Gf.Vec3f(*scale))
    stage.Save()
    return path


def prim_stage(path, kind, **attrs):
    from pxr import UsdGeom

    stage = new_stage(path)
    prim = getattr(UsdGeom, kind).Define(stage, f"/World/{kind}")
    for name, value in attrs.items():
        prim.GetPrim().GetAttribute(name).Set(value)
    stage.Save()
    return path


def mesh_stage(path, mesh, name="Rock", subdivision="none"):
    from pxr import UsdGeom, Vt

    stage = new_stage(path)
    m = UsdGeom.Mesh.Define(stage, f"/World/{name}")
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(mesh.vertices, np.float32)))
    m.CreateFaceVertexCountsAttr([3] * len(mesh.faces))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(mesh.faces, np.int32).reshape(-1)))
    m.CreateSubdivisionSchemeAttr(subdivision)
    stage.Save()
    return path


def torus_mesh(major=1.0, minor=0.35, around=64, across=32):
    """A closed torus (genus 1) about the z axis, ``around`` x ``across`` quads split in two."""
    import trimesh

    u = np.linspace(0, 2 * np.pi, around, endpoint=False)
    v = np.linspace(0, 2 * np.pi, across, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = major + minor * np.cos(vv)
    pts = np.stack([ring * np.cos(uu), ring * np.sin(uu), minor * np.sin(vv)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(around), np.arange(across), indexing="ij")
    a, b = i * across + j, ((i + 1) % around) * across + j
    c, d = ((i + 1) % around) * across + (j + 1) % across, i * across + (j + 1) % across
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return trimesh.Trimesh(pts, faces, process=False)


def _from_manifold(m):
    import trimesh

    out = m.to_mesh64()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False)


def l_block_mesh():
    """An L-shaped block (2 x 1 x 1 with a 1 x 1 x 1 block on one end), as one closed mesh."""
    import manifold3d as mf

    a = mf.Manifold.cube([2.0, 1.0, 1.0])
    b = mf.Manifold.cube([1.0, 1.0, 1.0]).translate([0.0, 1.0, 0.0])
    return _from_manifold(a + b)


def holed_block_mesh():
    """A 1 x 1 x 0.5 block with a round through-hole of radius 0.2 (genus 1, flat faces)."""
    import manifold3d as mf

    block = mf.Manifold.cube([1.0, 1.0, 0.5], center=True)
    hole = mf.Manifold.cylinder(1.0, 0.2, 0.2, 48, center=True)
    return _from_manifold(block - hole)


def two_bodies_mesh():
    """Two disjoint closed bodies in one mesh: a cube and a sphere beside it."""
    import manifold3d as mf

    cube = mf.Manifold.cube([0.6, 0.6, 0.6], center=True)
    ball = mf.Manifold.sphere(0.35, 48).translate([1.2, 0.0, 0.0])
    return _from_manifold(cube + ball)


def shipped_scan_path():
    """The Stanford bunny that pybullet's data package ships (a real scan, not made by our code)."""
    import os

    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), "bunny.obj")
