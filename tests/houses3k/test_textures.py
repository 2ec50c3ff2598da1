import numpy as np
import pytest

from houses3k.builder import build_geometry, build_house
from houses3k.model.ids import parse_house_id
from houses3k.model.materials import MATERIALS
from houses3k.texture.paint import texture_house
from houses3k.texture.patterns import DETAIL, N_PARAMS, PATTERNS, SCALE, TEXEL_M, paint_material


def test_no_two_charts_of_a_material_share_texture(vocab):
    house = build_house("BAT1_SETA_HOUSE5", vocab=vocab)
    atlas_charts = house.face_chart
    g = house.geometry
    wall = MATERIALS.index("wall")
    # the two largest wall charts (two facades)
    areas = np.bincount(atlas_charts, weights=g.face_areas * (g.face_material == wall))
    c1, c2 = np.argsort(areas)[-2:]
    from houses3k.texture.paint import DEFAULT_TEXELS_PER_M
    from houses3k.texture.uvmap import build_atlas

    atlas = build_atlas(g.vertices, g.faces, g.face_normals, g.face_material, g.face_part, DEFAULT_TEXELS_PER_M)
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


def test_contrast_lifts_dark_paints_and_zero_contrast_changes_nothing(vocab):
    hid = parse_house_id("BAT5_SETA_HOUSE41")   # charcoal panels and a dark membrane roof
    g = build_geometry(5, 41, 0, vocab)
    base = texture_house(hid, g, vocab)
    zero = texture_house(hid, g, vocab, contrast=0.0)
    lifted = texture_house(hid, g, vocab, contrast=1.0)
    assert np.array_equal(base.texture, zero.texture) and "contrast" not in zero.meta["texture"]
    assert lifted.meta["texture"]["contrast"] == 1.0
    roof = MATERIALS.index("roof")
    texels = np.zeros(base.texture.shape[:2], dtype=bool)
    # texels of roof charts: mark each roof face's UV centroid
    uv = base.uv[g.face_material == roof].mean(axis=1)
    H, W = texels.shape
    rows = np.clip(((1 - uv[:, 1]) * H).astype(int), 0, H - 1)
    cols = np.clip((uv[:, 0] * W).astype(int), 0, W - 1)
    def lum(t):
        return t[rows, cols].astype(np.float64).mean(axis=1)
    assert lum(lifted.texture).mean() > lum(base.texture).mean() + 10   # off black
    # the lift compresses tones towards grey; the heavier wear (dust, patches, sheet-to-sheet
    # tone) keeps the spread from shrinking with them
    assert lum(lifted.texture).std() > 0.85 * lum(base.texture).std()


def test_texture_settings_come_from_the_dataset_then_the_adopted_redesigns(modules_copy):
    from houses3k.model.vocabulary import load_vocabulary
    from houses3k.texture.redesigns import TextureParams, texture_params

    (modules_copy / "texture_redesigns.toml").write_text(
        '[BAT2_SETB]\nseed = 0\ndetail = 1.6\nvariant = 1\ncontrast = 1.0\ntries = 2\nreason = "a test"\n')
    vocab = load_vocabulary(modules_copy)
    hid = parse_house_id("BAT2_SETB_HOUSE8")
    assert texture_params(hid, 0, vocab) == TextureParams(1.6, 1, 1.0)
    assert texture_params(hid, 1, vocab) == TextureParams()            # adopted for seed 0 only
    assert texture_params(parse_house_id("BAT2_SETC_HOUSE8"), 0, vocab) == TextureParams()
    ds = {"BAT2_SETB_HOUSE8": {"detail": 2.56, "variant": 2, "contrast": 2.0}}
    assert texture_params(hid, 0, vocab, ds) == TextureParams(2.56, 2, 2.0)
    house = build_house(hid, vocab=vocab)   # what the env builds in memory is what generate writes
    assert house.meta["texture"]["detail"] == 1.6 and house.meta["texture"]["contrast"] == 1.0
    assert not np.array_equal(house.texture, build_house(hid, vocab=vocab, detail=1.0, variant=0,
                                                         contrast=0.0).texture)


def test_a_bad_redesign_entry_names_the_file_and_key(modules_copy):
    import pytest

    from houses3k.model.vocabulary import ModuleFileError, load_vocabulary

    path = modules_copy / "texture_redesigns.toml"
    path.write_text("[BAT13_SETB]\ndetail = 1.6\n")
    with pytest.raises(ModuleFileError, match=r"texture_redesigns.toml: \[BAT13_SETB\]: keys name a batch"):
        load_vocabulary(modules_copy)
    path.write_text("[BAT2_SETB]\ndetail = -1\n")
    with pytest.raises(ModuleFileError, match=r"\[BAT2_SETB\]\.detail: expected a number"):
        load_vocabulary(modules_copy)


def test_charts_seen_from_below_get_fewer_texels_and_the_base_fewest(vocab):
    from houses3k.texture.uvmap import BASE_DENSITY, UNDERSIDE_DENSITY, build_atlas

    g = build_geometry(6, 44, 0, vocab)   # deep eaves: soffits
    atlas = build_atlas(g.vertices, g.faces, g.face_normals, g.face_material, g.face_part, 50.0)
    fc = atlas.face_chart
    down = np.zeros(len(atlas.x0), dtype=bool)
    np.logical_or.at(down, fc, g.face_normals[:, 2] < -0.9)
    assert set(np.unique(atlas.density[~down])) == {50.0}
    assert set(np.unique(atlas.density[down])) == {50.0 * UNDERSIDE_DENSITY, 50.0 * BASE_DENSITY}
    # the texel's metric coordinates step by the chart's own texel size
    flat, chart, lu, lv, bounds = atlas.texels
    base = np.flatnonzero(atlas.density == 50.0 * BASE_DENSITY)[0]
    sel = chart == base
    steps = np.unique(np.round(np.diff(np.unique(lu[sel])), 4))
    assert np.isclose(steps.min(), 1 / (50.0 * BASE_DENSITY), atol=1e-3)


@pytest.mark.parametrize("pattern", sorted(PATTERNS))
def test_every_pattern_paints_its_elements_in_colour_range(pattern):
    rng = np.random.default_rng(0)
    n = 20_000
    lu = rng.uniform(0, 6, n).astype(np.float32)
    lv = rng.uniform(0, 4, n).astype(np.float32)
    cs = np.full(n, 12345, dtype=np.int64)
    tix = np.arange(n, dtype=np.int64)
    pal = np.array([[0.5, 0.4, 0.3], [0.45, 0.35, 0.3]], dtype=np.float32)
    acc = np.array([0.2, 0.2, 0.2], dtype=np.float32)
    prm = np.zeros(N_PARAMS)
    prm[SCALE], prm[DETAIL], prm[TEXEL_M] = 0.3 if pattern != "gravel" else 0.045, 1.0, 0.02
    out = paint_material(pattern, lu, lv, cs, tix, pal, acc, prm)
    assert out.shape == (3, n) and out.dtype == np.float32
    assert np.isfinite(out).all() and out.min() >= 0.0 and out.max() <= 1.0
    assert out.std(axis=1).max() > 0.01   # not one flat colour
    assert np.array_equal(out, paint_material(pattern, lu, lv, cs, tix, pal, acc, prm))


def test_texels_are_quantised_and_placed_as_numpy_does():
    # the atlas's bytes are the dataset's: the one-pass kernel must round exactly as
    # (out * 255 + 0.5).astype(uint8) in float32, at the half-way points too
    from houses3k.texture.paint import _put_texels

    k = np.arange(256, dtype=np.float32)
    edges = np.concatenate([(k - 0.5) / 255, (k + 0.5) / 255, k / 255,
                            np.nextafter((k + 0.5) / np.float32(255), np.float32(2)),
                            np.nextafter((k - 0.5) / np.float32(255), np.float32(-1))])
    rng = np.random.default_rng(3)
    values = np.concatenate([np.clip(edges, 0, 1), rng.random(3000, dtype=np.float32)]).astype(np.float32)
    out = values[: len(values) // 3 * 3].reshape(-1, 3)
    flat = rng.permutation(2 * len(out))[: len(out)]
    want = np.full((2 * len(out), 3), 128, np.uint8)
    want[flat] = (out * 255 + 0.5).astype(np.uint8)
    got = np.full_like(want, 128)
    _put_texels(np.ascontiguousarray(out.T), flat, got)
    assert np.array_equal(got, want)


def test_the_32_bit_hash_is_the_64_bit_formula_modulo_2_32():
    # h01 is emitted on 32-bit integers so that it vectorises; the atlas bytes are those of the
    # formula worked in Python integers, negative and large arguments included
    from numba import njit

    from houses3k.texture.patterns import h01, ifloor

    def reference(a, b, c):
        m = 0xFFFFFFFF
        h = (a * 0x9E3779B1 + b * 0x85EBCA77 + c * 0xC2B2AE3D + 0x27D4EB2F) & m
        h ^= h >> 16
        h = (h * 0x7FEB352D) & m
        h ^= h >> 15
        h = (h * 0x846CA68B) & m
        h ^= h >> 16
        return (h >> 8) / 16777216.0

    rng = np.random.default_rng(5)
    args = np.concatenate([rng.integers(-2**40, 2**40, size=(300, 3)), rng.integers(-9, 9, size=(100, 3))])
    got = njit(lambda a: [h01(a[k, 0], a[k, 1], a[k, 2]) for k in range(a.shape[0])])(args)
    assert got == [reference(*map(int, row)) for row in args]
    xs = np.array([-2.5, -1.0, -1e-9, 0.0, 0.999, 3.0, 1234.5, -98765.25])
    assert njit(lambda v: [ifloor(v[k]) for k in range(v.shape[0])])(xs) == [int(np.floor(x)) for x in xs]


def test_shelf_packing_places_every_chart_once_inside_the_atlas_without_overlap():
    from houses3k.texture.uvmap import shelf_pack

    rng = np.random.default_rng(3)
    w, h = rng.integers(4, 90, 60), rng.integers(4, 90, 60)
    width, height, x0, y0 = shelf_pack(w, h)
    assert width >= 256 and width % 64 == 0 and height % 16 == 0
    assert (x0 + w <= width).all() and (y0 + h <= height).all() and (x0 >= 0).all() and (y0 >= 0).all()
    grid = np.zeros((height, width), dtype=np.int32)
    for k in range(len(w)):
        grid[y0[k]:y0[k] + h[k], x0[k]:x0[k] + w[k]] += 1
    assert grid.max() == 1 and grid.sum() == int((w * h).sum())
    # tallest first: the first shelf starts with the tallest chart, at the corner
    tallest = int(np.lexsort((np.arange(len(h)), -h))[0])
    assert (x0[tallest], y0[tallest]) == (0, 0)
    assert shelf_pack(w, h)[2].tolist() == x0.tolist()   # the same layout every time
