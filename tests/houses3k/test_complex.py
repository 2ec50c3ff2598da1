"""The complex batches (7-10) have the parts complex houses have: verandas, loggias, carports,
jettied upper storeys, courtyards narrower than the house is tall; each built as solid where it
is solid and air where it is open, in one watertight body. The other batches have none."""
import numpy as np
import pytest
import trimesh

from houses3k.builder import build_geometry
from houses3k.design.sampler import sample_design
from houses3k.gallery import PARTS

COMPLEX = (7, 8, 9, 10)


@pytest.fixture(scope="module")
def designs(vocab):
    return {(b, n): sample_design(vocab, b, n, 0) for b in range(1, 13) for n in range(1, 51)}


def _first(designs, batch, part):
    return next(n for (b, n), d in sorted(designs.items()) if b == batch and PARTS[part](d))


def test_complex_batches_have_each_part_often_and_the_others_none(designs):
    count = {(b, p): sum(PARTS[p](designs[(b, n)]) for n in range(1, 51)) for b in range(1, 13) for p in PARTS}
    for batch, part in ((7, "carport"), (9, "carport"), (8, "loggia"), (9, "loggia"), (10, "jetty"),
                        (10, "veranda"), (7, "jetty")):
        assert count[(batch, part)] >= 5, (batch, part, count[(batch, part)])
    for b in set(range(1, 13)) - set(COMPLEX):
        d = [designs[(b, n)] for n in range(1, 51)]
        assert not any(x.jetties or x.loggias or x.carports for x in d)
        assert not any(x.porch is not None and x.porch.wrap_side == "left" for x in d)


def test_courtyards_are_narrower_than_the_house_is_tall(designs):
    courts = [d for (b, _), d in designs.items() if b in COMPLEX and d.style["structure"] == "courtyard"]
    assert len(courts) >= 10
    for d in courts:
        main, w0, w1 = d.volumes[0], d.volumes[1], d.volumes[2]
        gap = w1.x0 - w0.x1
        assert 0.5 < gap < main.top_z, (d.number, gap, main.top_z)


def _occupied(g, points):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(g.vertices.astype(np.float32)), o3d.core.Tensor(g.faces.astype(np.uint32)))
    pts = np.array(points, dtype=np.float32) - g.offset.astype(np.float32)
    return scene.compute_occupancy(o3d.core.Tensor(pts), nsamples=3).numpy() > 0.5


def _one_body(g):
    mesh = trimesh.Trimesh(g.vertices, g.faces, process=False)
    assert mesh.is_watertight and mesh.is_volume and mesh.body_count == 1


def test_a_carport_is_a_roof_on_posts_with_air_beneath(vocab, designs):
    n = _first(designs, 9, "carport")
    g = build_geometry(9, n, 0, vocab)
    _one_body(g)
    (c,) = g.design.carports
    ym = (c.y0 + c.y1) / 2
    xm = c.x + c.side * c.width / 2
    got = _occupied(g, [(xm, ym, c.height / 2), (xm, ym, c.height + c.roof_m / 2), (c.x - c.side * 0.5, ym, 1.0)])
    assert got.tolist() == [False, True, True]   # air under the roof, the roof, the house


def test_a_loggia_is_a_recess_with_a_door_in_its_back_wall(vocab, designs):
    n = _first(designs, 8, "loggia")
    g = build_geometry(8, n, 0, vocab)
    _one_body(g)
    (lg,) = g.design.loggias
    main = g.design.volumes[0]
    xm, z = (lg.x0 + lg.x1) / 2, lg.floor_z + 1.6
    got = _occupied(g, [(xm, lg.y - lg.depth / 2, z), (lg.x0 - 0.3, lg.y - lg.depth / 2, z),
                        (xm, lg.y - lg.depth - 0.5, lg.floor_z + 2.5)])
    assert got.tolist() == [False, True, True]   # the recess, the wall beside it, the house behind
    # the windows it cut are gone; its back wall has the door
    doors = [o for o in g.design.openings if o.style == "loggia_door"]
    assert len(doors) == 1 and abs(doors[0].face.origin[1] - (lg.y - lg.depth)) < 1e-9
    front = [o for o in g.design.openings if o.host == "main" and o.face.normal == (0.0, 1.0)
             and abs(o.face.origin[1] - main.y1) < 1e-9 and o.z0 >= lg.floor_z]
    for o in front:
        x0, x1 = sorted(o.face.point(o.u - o.width / 2, 0)[0:1] + o.face.point(o.u + o.width / 2, 0)[0:1])
        assert x1 <= lg.x0 or x0 >= lg.x1


def test_a_jetty_stands_out_over_the_ground_floor_and_carries_the_upper_windows(vocab, designs):
    n = _first(designs, 10, "jetty")
    g = build_geometry(10, n, 0, vocab)
    _one_body(g)
    (j,) = g.design.jetties
    xm, yo = (j.x0 + j.x1) / 2, (j.y + j.face_y) / 2
    got = _occupied(g, [(xm, yo, j.z + 1.0), (xm, yo, j.z - 0.8), (xm, j.y - j.side * 0.5, j.z - 0.8)])
    assert got.tolist() == [True, False, True]   # the jettied storey, air below it, the ground floor
    upper = [o for o in g.design.openings if o.host == "main" and o.z0 >= j.z and o.face.normal == (0.0, j.side)
             and j.x0 <= o.face.point(o.u, 0)[0] <= j.x1]
    assert upper and all(abs(o.face.origin[1] - j.face_y) < 1e-9 for o in upper)


def test_jetties_stand_clear_of_the_porch_under_the_eave_with_room_for_their_windows(designs):
    jetties = [(d, j) for (b, _), d in designs.items() if b in COMPLEX for j in d.jetties]
    assert len(jetties) >= 20
    assert {j.side for _, j in jetties} <= {1.0, -1.0}
    for d, j in jetties:
        p, main = d.porch, d.volumes[0]
        if p is not None and j.side > 0:   # a porch roof below would hide the overhang's underside
            assert j.x1 <= p.x0 or j.x0 >= p.x1, (d.batch, d.number)
        assert j.eave_m >= max(main.roof.overhang_m, j.projection + 0.15) - 1e-9, (d.batch, d.number)
        on_face = [o for o in d.openings if o.face.normal == (0.0, j.side) and abs(o.face.origin[1] - j.face_y) < 1e-9]
        for o in on_face:   # each window on the jetty's face stays under its sloping top
            assert o.height >= 1.0 - 1e-9 and o.z0 + o.height <= j.top_front - 0.1, (d.batch, d.number)


def test_a_veranda_wraps_the_free_side(vocab, designs):
    n = _first(designs, 10, "veranda")
    d = designs[(10, n)]
    main = d.volumes[0]
    assert d.porch.depth >= 2.8 and d.porch.wrap_side in ("left", "right")
    g = build_geometry(10, n, 0, vocab)
    _one_body(g)
    side = 1 if d.porch.wrap_side == "right" else -1
    x = (main.x1 if side > 0 else main.x0) + side * d.porch.depth / 2
    got = _occupied(g, [(x, (main.y0 + main.y1) / 2, d.porch.deck_z + 1.2)])
    assert got.tolist() == [False]   # the covered space beside the house is open
