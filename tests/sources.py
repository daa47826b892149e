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
