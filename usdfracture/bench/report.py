"""What every benchmark section writes: a CSV table and a PNG chart (matplotlib, no GUI)."""
from __future__ import annotations

import csv


def write_csv(path: str, rows: list[dict]) -> None:
    """Rows of dicts as CSV; the columns are every key seen, the first key of the rows first."""
    first = next(iter(rows[0])) if rows else None
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k != first, k))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def figure(width: float = 6.0, height: float = 4.2, ncols: int = 1):
    """A (figure, axes) pair drawn off-screen (axes: an array of ``ncols`` when more than one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(1, ncols, figsize=(width, height), dpi=120)


def save(fig, ax, path: str, *, legend_size: float = 7) -> None:
    """Grid, legend, tight layout, and a PNG without the matplotlib version in its metadata. ax:
    one axes or several."""
    import matplotlib.pyplot as plt

    for a in ax if isinstance(ax, (list, tuple)) or hasattr(ax, "shape") else [ax]:
        a.grid(True, which="both", alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def concrete_cube(folder: str, size: float = 1.0, name: str = "cube.usda") -> str:
    """A stage like the repository's ``examples/cube.usda`` (a concrete cube of side ``size`` m
    standing on z = 0, density 2400 kg/m^3, static / dynamic friction 0.7 / 0.6), written into
    ``folder``: the benchmarks need no checkout beside the installed package."""
    import os

    from pxr import Gf, Usd, UsdGeom, UsdPhysics, UsdShade

    path = os.path.join(folder, name)
    stage = Usd.Stage.CreateNew(path)
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    cube = UsdGeom.Cube.Define(stage, "/World/Cube")
    cube.CreateSizeAttr(size)
    cube.AddTranslateOp().Set(Gf.Vec3d(0, 0, size / 2))
    prim = cube.GetPrim()
    UsdPhysics.CollisionAPI.Apply(prim)
    UsdPhysics.RigidBodyAPI.Apply(prim)
    UsdPhysics.MassAPI.Apply(prim).CreateDensityAttr(2400.0)
    material = UsdShade.Material.Define(stage, "/World/Looks/Concrete")
    api = UsdPhysics.MaterialAPI.Apply(material.GetPrim())
    api.CreateStaticFrictionAttr(0.7)
    api.CreateDynamicFrictionAttr(0.6)
    api.CreateRestitutionAttr(0.1)
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material, UsdShade.Tokens.weakerThanDescendants, "physics")
    stage.Save()
    return path
