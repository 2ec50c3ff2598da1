"""USD export (usd-core): one UsdGeom.Mesh with a face-varying ``st`` primvar, a
UsdPreviewSurface material per part (under a ``Materials`` scope) bound through GeomSubsets
that partition the faces, the atlas referenced by relative path; ``metersPerUnit = 1``,
``upAxis = Z``. The files pass every validator usd-core registers (a test runs them)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from groundwork.atomic import atomic_path
from houses3k.export.obj import corner_uvs, texture_name
from houses3k.model.house import House
from houses3k.model.materials import MATERIALS

ROUGHNESS = {"glass": 0.05, "roof": 0.7, "door": 0.5, "frame": 0.5}


def write_usd(house: House, directory: Path, stem: str) -> Path:
    """Write ``stem.usdc`` beside the atlas PNG written by the OBJ exporter (or alone)."""
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{stem}.usdc"
    g = house.geometry
    uv, uv_idx = corner_uvs(house)
    with atomic_path(target) as tmp:
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        stage.GetRootLayer().customLayerData = {"houses3k:id": str(house.id),
                                                "houses3k:generator_version": house.meta["generator_version"]}
        root = UsdGeom.Xform.Define(stage, "/House")
        stage.SetDefaultPrim(root.GetPrim())
        mesh = UsdGeom.Mesh.Define(stage, "/House/Mesh")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(g.vertices.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(g.faces), 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(g.faces.reshape(-1).astype(np.int32)))
        lo, hi = g.bounds.astype(np.float64)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*lo.tolist()), Gf.Vec3f(*hi.tolist())]))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                      UsdGeom.Tokens.faceVarying)
        st.Set(Vt.Vec2fArray.FromNumpy(uv.astype(np.float32)))
        st.SetIndices(Vt.IntArray.FromNumpy(uv_idx.reshape(-1).astype(np.int32)))
        binding = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
        # every triangle has exactly one material: the subsets partition the mesh's faces
        binding.SetMaterialBindSubsetsFamilyType(UsdGeom.Tokens.partition)
        UsdGeom.Scope.Define(stage, "/House/Materials")
        tex_path = f"./{texture_name(stem)}"
        for mi in np.unique(g.face_material).tolist():
            name = MATERIALS[mi]
            path = f"/House/Materials/{name}"
            mat = UsdShade.Material.Define(stage, path)
            surf = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
            surf.CreateIdAttr("UsdPreviewSurface")
            surf.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(ROUGHNESS.get(name, 0.85))
            surf.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
            reader = UsdShade.Shader.Define(stage, f"{path}/stReader")
            reader.CreateIdAttr("UsdPrimvarReader_float2")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
            reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
            tex = UsdShade.Shader.Define(stage, f"{path}/Albedo")
            tex.CreateIdAttr("UsdUVTexture")
            tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(tex_path))
            tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
            tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
            tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
            surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
            mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
            faces = np.nonzero(g.face_material == mi)[0].astype(np.int32)
            subset = UsdGeom.Subset.CreateGeomSubset(mesh, name, UsdGeom.Tokens.face,
                                                     Vt.IntArray.FromNumpy(faces), "materialBind")
            UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(mat)
        stage.GetRootLayer().Save()
        del stage
    return target
