"""The non-house shapes: every family builds one closed body on the ground with its ground truth
on its surface, for any seed; a set is the same bytes for the same seed, however many processes
build it, resumes without building again, and refuses bad ids in one line."""
import json

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from houses3k.shapes.collection import generate_shapes, obj_bytes, read_shape_mesh
from houses3k.shapes.families import FAMILIES
from houses3k.shapes.shape import ShapeError, ShapeId, build_shape


def _check_body(shape):
    mesh = trimesh.Trimesh(shape.vertices, shape.faces, process=False)
    assert mesh.is_watertight and mesh.is_volume and mesh.body_count == 1, shape.id.name
    lo, hi = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
    assert lo[2] == pytest.approx(0.0, abs=1e-9) and np.allclose((lo + hi)[:2] / 2, 0.0, atol=1e-9)
    _, dist, _ = trimesh.proximity.closest_point(mesh, shape.points[:256])
    assert dist.max() < 1e-6 * float(np.max(hi - lo))
    # the base on the ground is never seen: no ground-truth point lies on it
    assert not np.any((shape.points[:, 2] < 1e-6) & (shape.normals[:, 2] < -0.999))


def test_every_family_builds_one_closed_body_on_the_ground_across_sizes():
    sizes = {}
    for i in range(3 * len(FAMILIES)):
        shape = build_shape(ShapeId(0, i), n_points=512)
        _check_body(shape)
        sizes.setdefault(shape.id.family, []).append(float(shape.size_m.max()))
    assert list(sizes) == list(FAMILIES)   # the families in turn
    every = [s for v in sizes.values() for s in v]
    assert min(every) < 5 and max(every) > 40   # a statue's scale to a city block's


@given(seed=st.integers(0, 2**31 - 1), index=st.integers(0, 10_000))
def test_any_shape_of_any_seed_is_one_closed_body(seed, index):
    _check_body(build_shape(ShapeId(seed, index), n_points=256))


def test_a_shape_is_the_same_bytes_for_the_same_id_and_differs_across_seeds():
    a, b = build_shape(ShapeId(3, 7)), build_shape(ShapeId(3, 7))
    assert obj_bytes(a) == obj_bytes(b) and np.array_equal(a.points, b.points)
    assert obj_bytes(build_shape(ShapeId(4, 7))) != obj_bytes(a)
    assert ShapeId.parse(a.id.name) == ShapeId(3, 7) and a.id.name == "SHAPE_S3_0007"
    for bad in ("SHAPE_S3_7", "shape_s3_0007", "SHAPE_S-1_0001", "HOUSE"):
        with pytest.raises(ShapeError, match="is not a shape id"):
            ShapeId.parse(bad)
    with pytest.raises(ShapeError, match=">= 0"):
        ShapeId(0, -1)


def test_a_set_is_written_with_its_manifest_resumed_and_the_same_from_two_processes(tmp_path, monkeypatch):
    one = generate_shapes(tmp_path / "one", 4, seed=5, workers=1, progress=False)
    two = generate_shapes(tmp_path / "two", 4, seed=5, workers=2, progress=False)
    assert one["shapes_hash"] == two["shapes_hash"] and one["count"] == 4
    for name in ("SHAPE_S5_0000.obj", "SHAPE_S5_0003_gt.ply"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()
    v, f = read_shape_mesh(tmp_path / "one" / "SHAPE_S5_0001.obj")
    assert np.allclose(v, build_shape(ShapeId(5, 1)).vertices, atol=1e-6) and f.min() == 0
    meta = json.loads((tmp_path / "one" / "SHAPE_S5_0002.json").read_text())
    assert meta["family"] == list(FAMILIES)[2] and meta["gt_points"] == 10_000
    # a rerun builds nothing; a damaged file is built again, and the hash comes back
    import houses3k.shapes.collection as collection

    real = collection.write_shape
    monkeypatch.setattr(collection, "write_shape", lambda *a: pytest.fail("built again"))
    assert generate_shapes(tmp_path / "one", 4, seed=5, workers=1, progress=False) == one
    (tmp_path / "one" / "SHAPE_S5_0001.obj").write_text("v 0 0 0\n")
    built = []
    monkeypatch.setattr(collection, "write_shape", lambda sid, out: built.append(sid) or real(sid, out))
    assert generate_shapes(tmp_path / "one", 4, seed=5, workers=1, progress=False) == one
    assert built == [ShapeId(5, 1)]
    with pytest.raises(ValueError, match="at least 1 shape"):
        generate_shapes(tmp_path / "none", 0)


def test_the_command_writes_the_set_and_its_contact_sheet(tmp_path, capsys):
    from PIL import Image

    from houses3k.cli import main

    assert main(["shapes", "--out", str(tmp_path / "s"), "--count", "3", "--workers", "1",
                 "--gallery", str(tmp_path / "sheet.png")]) == 0
    out = capsys.readouterr().out
    assert "3 shapes of seed 0" in out and "footprint 1, tower 1, dome 1" in out
    img = np.asarray(Image.open(tmp_path / "sheet.png"))
    assert img.shape[1] == 6 * 240 and img.std() > 20   # drawn, not blank


def test_a_shape_painted_with_a_texture_set_keeps_its_body_and_takes_the_sets_paints():
    from houses3k.model.materials import MATERIALS
    from houses3k.shapes.shape import parse_target
    from houses3k.shapes.texture import paint_house_of, texture_shape

    assert parse_target("SHAPE_S0_0003_SETB") == (ShapeId(0, 3), "B")
    assert parse_target("SHAPE_S0_0003") == (ShapeId(0, 3), None)
    with pytest.raises(ShapeError, match="textured"):
        parse_target("SHAPE_S0_0003_SETZ")
    shape = build_shape(ShapeId(0, 5))   # terraced: flat tops and walls
    uv, image, material = texture_shape(shape, "B", texels_per_m=10.0)
    assert uv.shape == (len(shape.faces), 3, 2) and 0 <= uv.min() and uv.max() <= 1
    tops = shape.vertices[shape.faces].mean(axis=1)[:, 2] > 0.1   # not the base
    names = {MATERIALS[m] for m in np.unique(material[tops])}
    assert names == {"wall", "roof"} and image.dtype == np.uint8 and image.std() > 5
    again, other = texture_shape(shape, "B", texels_per_m=10.0)[1], texture_shape(shape, "D", texels_per_m=10.0)[1]
    assert np.array_equal(image, again) and not np.array_equal(image, other)
    assert paint_house_of(shape, "D").set == "D"
