"""houses3k.Dataset: a generated dataset read back by id, index, batch and set, checked against
its manifest, and fed to a torch DataLoader as it is."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from houses3k import Dataset
from houses3k.reader import DatasetError


def test_houses_by_id_index_batch_and_set(small_dataset):
    root, manifest = small_dataset
    ds = Dataset(root, verify=True)
    assert len(ds) == manifest["houses"] == 4 and ds.dataset_hash == manifest["dataset_hash"]
    assert ds.houses(batch=6) == ["BAT6_SETA_HOUSE44", "BAT6_SETB_HOUSE44"]
    assert ds.houses(set="B") == ["BAT1_SETB_HOUSE44", "BAT6_SETB_HOUSE44"]
    assert ds.houses(among=["BAT6_SETB_HOUSE44", "BAT9_SETA_HOUSE1"]) == ["BAT6_SETB_HOUSE44"]
    rec = ds["BAT6_SETA_HOUSE44"]
    assert str(rec.id) == rec.meta["id"] == "BAT6_SETA_HOUSE44"
    assert rec.mesh.visual.kind == "texture" and rec.mesh.visual.material.image is not None
    shape = rec.mesh.copy()
    shape.merge_vertices(merge_tex=True, merge_norm=True)   # the UV seams split its vertices
    assert shape.is_watertight and shape.is_volume
    solid = rec.solid   # welded as written, without the texture
    assert solid.is_watertight and solid.is_volume and solid.body_count == 1
    assert np.allclose(solid.bounds, rec.mesh.bounds) and len(solid.faces) == len(rec.mesh.faces)
    assert solid.volume == pytest.approx(shape.volume)
    assert np.array_equal(rec.mesh.vertices[rec.mesh.faces], solid.vertices[solid.faces])   # corner for corner
    assert rec.mesh.visual.uv.min() >= 0 and rec.mesh.visual.uv.max() <= 1   # on the house's own atlas
    import trimesh  # its spatial queries need rtree, which the base install brings

    _, dist, _ = trimesh.proximity.closest_point(solid, rec.points[:50])
    assert dist.max() < 1e-3   # the ground truth lies on the surface
    assert rec.points.shape == rec.normals.shape and rec.points.shape[1] == 3
    lo, hi = rec.mesh.bounds
    assert (rec.points >= lo - 1e-6).all() and (rec.points <= hi + 1e-6).all()
    assert [str(r.id) for r in ds] == [str(ds[i].id) for i in range(4)]
    with pytest.raises(KeyError, match="BAT2_SETA_HOUSE1 is not in the dataset"):
        ds["BAT2_SETA_HOUSE1"]
    with pytest.raises(ValueError, match="not a house id|expected"):
        ds["house 44"]
    with pytest.raises(IndexError):
        ds[4]


def test_a_dataset_that_is_not_whole_is_named(small_dataset, tmp_path):
    root, _ = small_dataset
    with pytest.raises(DatasetError, match="no such dataset folder"):
        Dataset(tmp_path / "none")
    copy = tmp_path / "ds"
    shutil.copytree(root, copy)
    (copy / "manifest.json").rename(copy / "manifest.bak")
    with pytest.raises(DatasetError, match="manifest.json: missing"):
        Dataset(copy)
    doc = json.loads((copy / "manifest.bak").read_text())
    doc["files"] = doc["files"][1:]
    (copy / "manifest.json").write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match="does not match its dataset_hash"):
        Dataset(copy)
    (copy / "manifest.bak").rename(copy / "manifest.json")
    ply = next(copy.rglob("*_gt.ply"))
    ply.write_bytes(ply.read_bytes()[:-8] + b"\0" * 8)
    assert len(Dataset(copy)) == 4          # sizes and presence only, by default
    with pytest.raises(DatasetError, match="sha256 differs"):
        Dataset(copy, verify=True)


def test_it_feeds_a_torch_data_loader_and_imports_no_torch(small_dataset):
    root, _ = small_dataset
    code = f"import sys, houses3k; ds = houses3k.Dataset({str(root)!r}); ds[0].points; print('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() \
        == "False"
    from torch.utils.data import DataLoader

    loader = DataLoader(Dataset(root), batch_size=2, collate_fn=lambda recs: [len(r.points) for r in recs])
    sizes = [n for batch in loader for n in batch]
    assert len(sizes) == 4 and all(n == sizes[0] for n in sizes) and np.all(np.asarray(sizes) > 1000)


def test_reading_the_houses_stays_light(small_dataset):
    """Each house's atlas is read once, as it is: trimesh's OBJ loader repacked the materials'
    shared atlas into an image several times its size, a house at a time."""
    root, _ = small_dataset
    # the peak of this process's own memory (VmHWM: ru_maxrss would carry the forking test runner's)
    code = ("import sys\nfrom houses3k import Dataset\nfor r in Dataset(sys.argv[1]):\n"
            "    assert r.mesh.visual.material.image is not None and r.solid.is_watertight\n"
            "hwm = next(ln for ln in open('/proc/self/status') if ln.startswith('VmHWM'))\n"
            "print(int(hwm.split()[1]) // 1024)")
    peak_mb = int(subprocess.run([sys.executable, "-c", code, str(root)], capture_output=True, text=True,
                                 check=True).stdout.split()[-1])
    assert peak_mb < 500, f"{peak_mb} MB to read 4 houses"
