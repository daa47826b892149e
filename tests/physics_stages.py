"""Hand-authored UsdPhysics stages with known answers (plain pxr calls, not our builder)."""
from __future__ import annotations

from pxr import Gf, UsdGeom, UsdPhysics, UsdShade

from sources import new_stage


def stage(path, *, up="Z", mpu=1.0, kpu=1.0, scene=True):
    """A new stage with /World as default prim and, unless told otherwise, a PhysicsScene."""
    s = new_stage(path, up=up, mpu=mpu, kpu=kpu)
    if scene:
        UsdPhysics.Scene.Define(s, "/World/PhysicsScene")
    return s


def material(s, path, *, friction=0.5, restitution=0.0, static=None, combine=None):
    """A physics material (static friction defaults to the dynamic one); combine: PhysX's combine
    mode for friction and restitution, authored as physxMaterial:*CombineMode when given."""
    from pxr import Sdf

    mat = UsdShade.Material.Define(s, path)
    api = UsdPhysics.MaterialAPI.Apply(mat.GetPrim())
    api.CreateStaticFrictionAttr(friction if static is None else static)
    api.CreateDynamicFrictionAttr(friction)
    api.CreateRestitutionAttr(restitution)
    if combine is not None:
        for name in ("frictionCombineMode", "restitutionCombineMode"):
            mat.GetPrim().CreateAttribute(f"physxMaterial:{name}", Sdf.ValueTypeNames.Token).Set(combine)
    return mat


def bind(prim, mat):
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(mat, UsdShade.Tokens.weakerThanDescendants, "physics")


def body(s, path, kind="Cube", *, translate=(0, 0, 0), rotate=None, size=1.0, radius=0.5, mass=None,
         velocity=None, angular=None):
    geom = getattr(UsdGeom, kind).Define(s, path)
    if kind == "Cube":
        geom.CreateSizeAttr(size)
    else:
        geom.CreateRadiusAttr(radius)
    geom.AddTranslateOp().Set(Gf.Vec3d(*translate))
    if rotate is not None:
        geom.AddRotateXYZOp().Set(Gf.Vec3f(*rotate))
    prim = geom.GetPrim()
    rb = UsdPhysics.RigidBodyAPI.Apply(prim)
    UsdPhysics.CollisionAPI.Apply(prim)
    if mass is not None:
        UsdPhysics.MassAPI.Apply(prim).CreateMassAttr(mass)
    if velocity is not None:
        rb.CreateVelocityAttr(Gf.Vec3f(*velocity))
    if angular is not None:
        rb.CreateAngularVelocityAttr(Gf.Vec3f(*angular))
    return prim


def ground(s, path="/World/Ground", *, axis="Z", rotate=None):
    plane = UsdGeom.Plane.Define(s, path)
    plane.CreateAxisAttr(axis)
    if rotate is not None:
        plane.AddRotateXYZOp().Set(Gf.Vec3f(*rotate))
    UsdPhysics.CollisionAPI.Apply(plane.GetPrim())
    return plane.GetPrim()
