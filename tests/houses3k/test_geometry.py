import numpy as np
import pytest
import trimesh

from houses3k.builder import build_geometry, build_house
from houses3k.design.sampler import sample_design
from houses3k.model.materials import MATERIALS

# two geometries from every batch, spread over the numbers
SAMPLE = [(b, n) for b in range(1, 13) for n in (1 + (7 * b) % 50, 44)]


@pytest.mark.parametrize("batch,number", SAMPLE)
def test_every_batch_is_watertight_one_body_on_the_ground(vocab, batch, number):
    g = build_geometry(batch, number, 0, vocab)   # raises unless manifold3d says NoError, one body
    mesh = trimesh.Trimesh(g.vertices, g.faces, process=False)
    assert mesh.is_watertight and mesh.is_volume
    assert mesh.body_count == 1
    assert np.isclose(mesh.volume, g.volume_m3, rtol=1e-4)
    assert mesh.euler_number == 2 - 2 * g.genus
    lo, hi = g.bounds
    assert lo[2] == 0.0                                  # ground at z = 0
    assert abs(lo[0] + hi[0]) < 1e-5 and abs(lo[1] + hi[1]) < 1e-5   # footprint centred
    assert 5.0 < hi[0] - lo[0] < 45.0 and 3.0 < hi[2] < 20.0          # metres, house-sized
    used = {MATERIALS[i] for i in np.unique(g.face_material)}
    assert {"wall", "roof", "glass", "frame", "door"} <= used


@pytest.mark.parametrize("batch,number", [(4, 10), (2, 5), (12, 20)])
def test_windows_are_recessed_solids_not_holes(vocab, batch, number):
    g = build_geometry(batch, number, 0, vocab)
    probes, expect = [], []
    for o in g.design.openings:
        if o.kind != "window" or o.host == "dormer":
            continue
        r, z = o.params["recess_m"], o.z0 + o.height * 0.3
        f = o.face
        frame = o.params["frame_m"]
        u = o.u + min(0.1, (o.width / 2 - frame) / 2) if o.params["mullions"] % 2 else o.u
        for d, du, inside in ((-r / 2, 0.0, False),               # air in the recess
                              (-r - 0.06, 0.0, True),              # solid behind the pane
                              (-r / 2, o.width / 2 + 0.2, True)):  # wall beside the opening
            x, y = f.point(u + du, d)
            probes.append(np.array([x, y, z]) - g.offset)
            expect.append(inside)
    assert len(probes) >= 6
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(g.vertices.astype(np.float32)), o3d.core.Tensor(g.faces.astype(np.uint32)))
    got = scene.compute_occupancy(o3d.core.Tensor(np.array(probes, dtype=np.float32)), nsamples=3).numpy() > 0.5
    assert (got == np.array(expect)).mean() > 0.97


def test_sets_share_geometry_exactly_and_differ_in_textures(vocab):
    a = build_house("BAT3_SETA_HOUSE12", vocab=vocab)
    b = build_house("BAT3_SETD_HOUSE12", vocab=vocab)
    assert np.array_equal(a.geometry.vertices, b.geometry.vertices)
    assert np.array_equal(a.geometry.faces, b.geometry.faces)
    assert a.texture.shape == b.texture.shape and not np.array_equal(a.texture, b.texture)
    assert a.paints["wall"] != b.paints["wall"]


def test_the_five_sets_use_every_roof_paint_of_their_batch_before_repeating_one(vocab):
    from houses3k.model.ids import HouseId
    from houses3k.texture.paint import choose_paints

    for batch in range(1, 13):
        roofs = vocab.batches[batch]["roof_paints"]
        for number in (1, 7, 44):
            got = [choose_paints(vocab, HouseId(batch, s, number), 0)["roof"] for s in "ABCDE"]
            assert len(set(got)) == min(5, len(set(roofs))), (batch, number, got)
            assert len(set(got[:len(roofs)])) == min(5, len(roofs))   # no repeat before each is used


def test_the_five_sets_take_five_distinct_wall_paints(vocab):
    from houses3k.model.ids import HouseId
    from houses3k.texture.paint import choose_paints

    for batch in (1, 6, 12):
        walls = {choose_paints(vocab, HouseId(batch, s, 7), 0)["wall"] for s in "ABCDE"}
        assert len(walls) == 5


def test_geometries_of_a_batch_differ(vocab):
    designs = [sample_design(vocab, 7, n, 0) for n in range(1, 51)]
    sizes = {
        (round(d.volumes[0].x1 - d.volumes[0].x0, 2), round(d.volumes[0].y1 - d.volumes[0].y0, 2)) for d in designs
    }
    assert len(sizes) == 50
    assert len({d.style["structure"] for d in designs}) >= 4
    assert len({d.style["roof"] for d in designs}) >= 2
    assert len({d.summary()["windows"] for d in designs}) >= 8


def test_batch6_house44_can_be_scanned_under_its_roof(vocab):
    d = sample_design(vocab, 6, 44, 0)
    assert d.porch is not None or d.volumes[0].roof.overhang_m >= 0.8
    assert all(sample_design(vocab, 6, n, 0).volumes[0].roof.overhang_m >= 0.9 for n in range(1, 51))


def test_same_geometry_after_building_others_in_the_same_process(vocab):
    first = build_geometry(8, 3, 0, vocab)
    for n in (1, 2, 4):
        build_geometry(10, n, 0, vocab)  # advances manifold3d's global id counter
    again = build_geometry(8, 3, 0, vocab)
    assert np.array_equal(first.vertices, again.vertices)
    assert np.array_equal(first.faces, again.faces)
    assert np.array_equal(first.face_material, again.face_material)
    assert np.array_equal(first.face_part, again.face_part)


def test_pinches_are_detected_and_repaired(vocab):
    # two cubes sharing only an edge: valid to manifold3d, not once merged by position
    import manifold3d as m3d

    from houses3k.mesh.watertight import closed_manifold_problem

    a = m3d.Manifold.cube([1, 1, 1])
    b = m3d.Manifold.cube([1, 1, 1]).translate([1, 1, 0])
    mesh = (a + b).to_mesh()
    v = np.asarray(mesh.vert_properties)[:, :3]
    _, inv = np.unique(np.round(v, 9), axis=0, return_inverse=True)
    faces = inv.reshape(-1)[np.asarray(mesh.tri_verts).reshape(-1, 3)]
    assert "not shared by exactly two" in closed_manifold_problem(faces)
    # BAT10_HOUSE21 has such a pinch between two band courses; the build repairs it
    g = build_geometry(10, 21, 0, vocab)
    assert closed_manifold_problem(g.faces) is None
    assert trimesh.Trimesh(g.vertices, g.faces, process=False).is_watertight


def _with_extra_part(monkeypatch, make_part):
    """build_geometry on BAT1_HOUSE3 with one more part unioned into the assembled solid."""
    import houses3k.builder as house_mod

    real = house_mod.assemble

    def assemble(design):
        solid, materials = real(design)
        extra, material = make_part(solid)
        tagged = extra.as_original()
        materials[tagged.original_id()] = material
        return solid + tagged, materials

    monkeypatch.setattr(house_mod, "assemble", assemble)


def test_a_house_with_a_detached_sliver_is_refused(vocab, monkeypatch):
    import manifold3d as m3d

    from houses3k.mesh.watertight import DetachedPartError

    def sliver(solid):  # 9 mm cube floating 5 cm above the roof
        lo, hi = np.asarray(solid.bounding_box()).reshape(2, 3)
        return m3d.Manifold.cube([0.009, 0.009, 0.009]).translate([0.0, 0.0, hi[2] + 0.05]), "trim"

    _with_extra_part(monkeypatch, sliver)
    with pytest.raises(
        DetachedPartError,
        match=r"BAT1_HOUSE3: the house is 2 separate bodies, expected one; "
        r"a detached part of 7.29e-07 m\^3 spans \[0.009, 0.009, 0.009\] m",
    ):
        build_geometry(1, 3, 0, vocab)


def test_a_sealed_pocket_is_filled_and_the_house_stays_one_shell(vocab, monkeypatch):
    import manifold3d as m3d

    from houses3k.mesh.watertight import shell_labels

    plain = build_geometry(1, 3, 0, vocab)

    def hollow_block(solid):  # a 1 m block beside the house with a sealed 0.5 m air pocket inside
        lo, hi = np.asarray(solid.bounding_box()).reshape(2, 3)
        block = m3d.Manifold.cube([1.0, 1.0, 1.0]).translate([hi[0] - 0.5, 0.0, 0.0])
        pocket = m3d.Manifold.cube([0.5, 0.5, 0.5]).translate([hi[0] - 0.25, 0.25, 0.25])
        return block - pocket, "plinth"

    _with_extra_part(monkeypatch, hollow_block)
    g = build_geometry(1, 3, 0, vocab)
    assert len(np.unique(shell_labels(g.faces))) == 1
    mesh = trimesh.Trimesh(g.vertices, g.faces, process=False)
    assert mesh.is_watertight and mesh.is_volume and mesh.body_count == 1
    assert np.isclose(g.volume_m3, mesh.volume, rtol=1e-9)
    # the block adds at most its solid 1 m^3: the pocket is filled, not subtracted again
    assert plain.volume_m3 < g.volume_m3 <= plain.volume_m3 + 1.0 + 1e-9
    assert g.volume_m3 > plain.volume_m3 + 0.5  # beyond the half that is outside the house
    assert set(np.unique(g.face_part)) == set(range(g.face_part.max() + 1))  # parts numbered without gaps


def test_shells_are_counted_by_shared_edges_not_shared_vertices():
    from houses3k.mesh.watertight import shell_labels, shell_volumes

    # two tetrahedra that meet at one vertex: one manifold3d component, two shells
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3], [0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]])
    labels = shell_labels(f)
    assert len(np.unique(labels)) == 2 and labels[0] != labels[4]
    vols = shell_volumes(v, f, labels)
    assert np.allclose(sorted(np.abs(vols)), [1 / 6, 1 / 6])


def test_the_old_builder_module_still_imports_with_a_deprecation_note():
    import importlib
    import sys

    import pytest

    sys.modules.pop("houses3k.house", None)
    with pytest.warns(DeprecationWarning, match="houses3k.house is deprecated"):
        old = importlib.import_module("houses3k.house")
    from houses3k.builder import build_geometry, build_house

    assert old.build_house is build_house and old.build_geometry is build_geometry
