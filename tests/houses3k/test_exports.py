import json

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdShade

from houses3k.builder import build_geometry
from houses3k.export.ply import read_ply
from houses3k.model.ids import house_dir, parse_house_id

HID = "BAT6_SETA_HOUSE44"


def _segment_dist(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def point_mesh_distance(points, vertices, faces, pad=1e-3):
    """Exact float64 distance from each point to the mesh (triangles whose box is within pad)."""
    tri = vertices[faces]
    lo, hi = tri.min(1) - pad, tri.max(1) + pad
    out = np.full(len(points), np.inf)
    for s in range(0, len(points), 500):
        p = points[s:s + 500]
        near = ((p[:, None, :] >= lo[None]) & (p[:, None, :] <= hi[None])).all(axis=2)
        pi, fi = np.nonzero(near)
        q, (a, b, c) = p[pi], (tri[fi, 0], tri[fi, 1], tri[fi, 2])
        n = np.cross(b - a, c - a)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        plane = np.einsum("ij,ij->i", q - a, n)
        proj = q - plane[:, None] * n
        inside = np.ones(len(q), dtype=bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("ij,ij->i", np.cross(v - u, proj - u), n) >= -1e-12
        d = np.where(inside, np.abs(plane),
                     np.minimum.reduce([_segment_dist(q, a, b), _segment_dist(q, b, c), _segment_dist(q, c, a)]))
        np.minimum.at(out[s:s + 500], pi, d)
    return out


def test_layout_and_naming(small_dataset):
    root, manifest = small_dataset
    d = house_dir(root, HID)
    assert d.as_posix().endswith("BATCH_6/Set_A/BAT6_SETA_HOUSE44")
    names = sorted(p.name for p in d.iterdir())
    assert names == sorted([f"{HID}.obj", f"{HID}.mtl", f"{HID}_albedo.jpg", f"{HID}.usdc",
                            f"{HID}_gt.ply", "meta.json"])
    assert manifest["houses"] == 4


def test_obj_round_trip_loads_with_texture_and_is_watertight(small_dataset):
    root, _ = small_dataset
    d = house_dir(root, HID)
    scene = trimesh.load(d / f"{HID}.obj", process=False)
    geoms = list(scene.geometry.values()) if isinstance(scene, trimesh.Scene) else [scene]
    assert geoms and all(isinstance(g.visual, trimesh.visual.TextureVisuals) for g in geoms)
    assert all(g.visual.material.image is not None for g in geoms)
    merged = trimesh.util.concatenate(geoms) if len(geoms) > 1 else geoms[0]
    merged = trimesh.Trimesh(merged.vertices, merged.faces, process=False)
    merged.merge_vertices()
    assert merged.is_watertight and merged.is_volume
    ref = build_geometry(6, 44)
    assert len(merged.faces) == len(ref.faces)
    assert np.allclose(np.sort(merged.vertices, axis=0), np.sort(ref.vertices, axis=0), atol=1e-6)


def test_usd_round_trip(small_dataset):
    root, _ = small_dataset
    d = house_dir(root, HID)
    stage = Usd.Stage.Open(str(d / f"{HID}.usdc"))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/House/Mesh"))
    ref = build_geometry(6, 44)
    assert len(mesh.GetPointsAttr().Get()) == len(ref.vertices)
    assert len(mesh.GetFaceVertexCountsAttr().Get()) == len(ref.faces)
    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    assert st.GetInterpolation() == UsdGeom.Tokens.faceVarying
    assert len(st.GetIndices()) == 3 * len(ref.faces)
    subsets = UsdGeom.Subset.GetAllGeomSubsets(mesh)
    covered = sum(len(s.GetIndicesAttr().Get()) for s in subsets)
    assert covered == len(ref.faces)
    for s in subsets:
        mat, _ = UsdShade.MaterialBindingAPI(s.GetPrim()).ComputeBoundMaterial()
        assert mat and mat.GetPath().name == s.GetPrim().GetName()
        tex = stage.GetPrimAtPath(f"{mat.GetPath()}/Albedo")
        path = tex.GetAttribute("inputs:file").Get().path
        assert path.startswith("./") and (d / path[2:]).exists()


def test_ground_truth_points_lie_on_the_surface_and_not_on_the_bottom(small_dataset):
    root, _ = small_dataset
    pts, nrm = read_ply(house_dir(root, HID) / f"{HID}_gt.ply")
    assert pts.shape == (10000, 3) and nrm.shape == (10000, 3)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1, atol=1e-5)
    ref = build_geometry(6, 44)
    # float64 throughout: float32 distance queries lose millimetres on long sliver triangles
    dist = point_mesh_distance(pts.astype(np.float64), ref.vertices, ref.faces)
    assert dist.max() < 1e-4
    on_bottom = (pts[:, 2] < 1e-5) & (nrm[:, 2] < -0.99)
    assert not on_bottom.any()
    # the sets of one geometry share their ground truth
    pts_b, _ = read_ply(house_dir(root, "BAT6_SETB_HOUSE44") / "BAT6_SETB_HOUSE44_gt.ply")
    assert np.array_equal(pts, pts_b)


def test_meta_and_manifest_hashes_match_the_files(small_dataset):
    import hashlib

    root, manifest = small_dataset
    meta = json.loads((house_dir(root, HID) / "meta.json").read_text())
    assert meta["id"] == HID and meta["batch"] == 6 and meta["set"] == "A" and meta["geometry"] == 44
    for key in ("style", "dimensions_m", "triangles", "genus", "seed", "generator_version"):
        assert key in meta
    for f in manifest["files"]:
        data = (root / f["path"]).read_bytes()
        assert len(data) == f["size"] and hashlib.sha256(data).hexdigest() == f["sha256"]
    assert len(manifest["files"]) == 4 * 6
    assert parse_house_id(meta["id"]).geometry_key == "BAT6_HOUSE44"


def test_corrupt_ply_gives_a_clear_error(tmp_path):

    p = tmp_path / "bad.ply"
    p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nend_header\n" + b"\0" * 7)
    with pytest.raises(ValueError, match="bad.ply: truncated"):
        read_ply(p)


def test_usd_of_every_batch_passes_every_registered_validator(tmp_path, vocab):
    from pxr import UsdValidation

    from houses3k.builder import build_house
    from houses3k.export.house_files import write_house
    from houses3k.model.ids import SETS, HouseId

    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    assert len(validators) >= 20   # usd-core's own schema, shader, subset and stage checks
    context = UsdValidation.ValidationContext(validators)
    for batch in range(1, 13):
        hid = HouseId(batch, SETS[batch % 5], 1 + (11 * batch) % 50)
        write_house(build_house(hid, vocab=vocab), tmp_path, ("usd",))   # the USD and the atlas it names
        stage = Usd.Stage.Open(str(house_dir(tmp_path, str(hid)) / f"{hid}.usdc"))
        errors = [e.GetMessage() for e in context.Validate(stage)]
        assert not errors, f"{hid}: {errors[:3]}"
        assert stage.GetPrimAtPath("/House/Materials").GetTypeName() == "Scope"
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/House/Mesh"))
        assert UsdGeom.Subset.GetFamilyType(mesh, "materialBind") == UsdGeom.Tokens.partition


def test_the_sets_of_a_geometry_write_one_obj_but_for_the_lines_naming_the_house(small_dataset):
    root, _ = small_dataset
    a = (house_dir(root, "BAT6_SETA_HOUSE44") / "BAT6_SETA_HOUSE44.obj").read_text().splitlines()
    b = (house_dir(root, "BAT6_SETB_HOUSE44") / "BAT6_SETB_HOUSE44.obj").read_text().splitlines()
    assert len(a) == len(b) and sum(x != y for x, y in zip(a, b, strict=True)) == 3   # header, mtllib, name
    assert a[3:] == b[3:]


def test_exporters_come_from_the_registry_for_write_house_and_formats(tmp_path, vocab, monkeypatch):
    from houses3k.builder import build_house
    from houses3k.dataset import GenerateConfig
    from houses3k.export import registry
    from houses3k.export.house_files import write_house

    assert registry.formats() == ("obj", "usd")
    assert not registry.EXPORTERS["ply"].optional   # the ground truth goes with every house

    def write_toy(job):
        path = job.folder / f"{job.stem}.txt"
        path.write_text(f"{len(job.house.geometry.faces)} faces\n")
        return [path]

    monkeypatch.setitem(registry.EXPORTERS, "toy", registry.Exporter("toy", write_toy, True, "a toy"))
    assert GenerateConfig(formats="toy,usd").format_tuple() == ("toy", "usd")
    meta = write_house(build_house(parse_house_id(HID), vocab=vocab), tmp_path, ("toy",))
    assert sorted(meta["files"]) == [f"{HID}.txt", f"{HID}_gt.ply"]
    with pytest.raises(ValueError, match="unknown stl; choose from obj, usd, toy"):
        GenerateConfig(formats="stl").format_tuple()
