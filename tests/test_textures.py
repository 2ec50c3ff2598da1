import numpy as np

from houses3k.house import MATERIALS, build_geometry, build_house
from houses3k.naming import parse_house_id
from houses3k.textures import texture_house


def test_no_two_charts_of_a_material_share_texture(vocab):
    house = build_house("BAT1_SETA_HOUSE5", vocab=vocab)
    atlas_charts = house.face_chart
    g = house.geometry
    wall = MATERIALS.index("wall")
    # the two largest wall charts (two facades)
    areas = np.bincount(atlas_charts, weights=g.face_areas * (g.face_material == wall))
    c1, c2 = np.argsort(areas)[-2:]
    from houses3k.uvmap import build_atlas

    atlas = build_atlas(g.vertices, g.faces, g.face_normals, g.face_material, g.face_part, 25.0)
    def patch(c):
        x, y = atlas.x0[c] + 2, atlas.y0[c] + 2
        return house.texture[y:y + 16, x:x + 16].astype(np.float64).ravel()
    a, b = patch(c1), patch(c2)
    assert np.corrcoef(a, b)[0, 1] < 0.9
    assert a.std() > 4 and b.std() > 4      # detail, not flat paint


def test_detail_raises_variation_and_flat_is_plain(vocab):
    hid = parse_house_id("BAT5_SETC_HOUSE9")
    g = build_geometry(5, 9, 0, vocab)
    lo = texture_house(hid, g, vocab, detail=0.5)
    hi = texture_house(hid, g, vocab, detail=2.0)
    flat = texture_house(hid, g, vocab, flat=True)
    def local_variation(h):   # mean difference between horizontally neighbouring texels
        t = h.texture.astype(np.float64)
        return np.abs(t[:, 1:] - t[:, :-1]).mean()
    assert local_variation(hi) > 1.2 * local_variation(lo)
    assert len(np.unique(flat.texture.reshape(-1, 3), axis=0)) <= len(MATERIALS) + 1
    assert hi.meta["texture"]["detail"] == 2.0


def test_textures_are_seeded_by_house_id(vocab):
    a1 = build_house("BAT2_SETB_HOUSE8", vocab=vocab)
    a2 = build_house("BAT2_SETB_HOUSE8", vocab=vocab)
    v1 = build_house("BAT2_SETB_HOUSE8", vocab=vocab, variant=1)
    assert np.array_equal(a1.texture, a2.texture)
    assert not np.array_equal(a1.texture, v1.texture)
