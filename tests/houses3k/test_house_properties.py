"""Properties that hold for every input (hypothesis): any house of any batch, set and seed is one
watertight body with its ground truth on its surface; house ids and range arguments round-trip and
refuse bad text in one line."""
import numpy as np
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from houses3k.mesh.groundtruth import ground_truth_points
from houses3k.model.ids import (
    N_BATCHES,
    N_HOUSES,
    SETS,
    HouseId,
    parse_house_id,
    parse_int_range,
    parse_set_range,
)

house_ids = st.builds(HouseId, st.integers(1, N_BATCHES), st.sampled_from(SETS), st.integers(1, N_HOUSES))
seeds = st.integers(0, 2**32 - 1)


@given(hid=house_ids, seed=seeds)
def test_any_house_is_one_watertight_body_with_its_ground_truth_on_its_surface(vocab, hid, seed):
    from houses3k import build_geometry

    g = build_geometry(hid.batch, hid.number, seed, vocab)   # raises unless manifold3d says one body
    mesh = trimesh.Trimesh(g.vertices, g.faces, process=False)
    assert mesh.is_watertight and mesh.is_volume and mesh.body_count == 1
    assert abs(mesh.volume - g.volume_m3) < 1e-6 * max(g.volume_m3, 1.0)
    pts, nrm = ground_truth_points(g, seed, n=256)
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    assert dist.max() < 1e-6 * max(np.ptp(g.vertices, axis=0))
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-6)
    assert pts[:, 2].min() >= g.vertices[:, 2].min() - 1e-9   # nothing under the ground


@given(hid=house_ids, pad=st.sampled_from(["", " ", "\t", "\n"]))
def test_house_ids_round_trip(hid, pad):
    assert parse_house_id(f"{pad}{hid}{pad}") == hid
    assert parse_house_id(str(hid)).relative_dir().name == str(hid)


@given(text=st.text(max_size=30))
def test_a_bad_house_id_is_refused_in_one_line(text):
    try:
        hid = parse_house_id(text)
    except ValueError as exc:
        assert "\n" not in str(exc) and "house" in str(exc)
    else:
        assert str(hid) == text.strip()


def _as_ranges(values: list[int]) -> str:
    """Sorted unique ints as the shortest range text: 1-3,7."""
    out, run = [], [values[0]]
    for v in values[1:]:
        if v == run[-1] + 1:
            run.append(v)
        else:
            out.append(run)
            run = [v]
    out.append(run)
    return ",".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else str(r[0]) for r in out)


@given(values=st.sets(st.integers(1, N_HOUSES), min_size=1))
def test_int_ranges_round_trip(values):
    ordered = sorted(values)
    assert parse_int_range(_as_ranges(ordered), 1, N_HOUSES, "houses") == ordered
    # any order, repeats and spaces name the same set
    shuffled = ", ".join(str(v) for v in reversed(ordered + ordered[:2]))
    assert parse_int_range(shuffled, 1, N_HOUSES, "houses") == ordered


@given(text=st.text(alphabet="0123456789,- x", max_size=12))
def test_a_bad_range_is_refused_in_one_line_naming_what_it_is(text):
    try:
        got = parse_int_range(text, 1, N_BATCHES, "batches")
    except ValueError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("batches: ")
    else:
        assert got and all(1 <= b <= N_BATCHES for b in got) and got == sorted(set(got))


@given(letters=st.sets(st.sampled_from(SETS), min_size=1), lower=st.booleans())
def test_set_ranges_round_trip(letters, lower):
    text = ",".join(sorted(letters))
    assert parse_set_range(text.lower() if lower else text) == sorted(letters)


@given(text=st.text(alphabet="ABCDEFZ,- a1", max_size=10))
def test_a_bad_set_range_is_refused_in_one_line(text):
    try:
        got = parse_set_range(text)
    except ValueError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("sets: ")
    else:
        assert got and set(got) <= set(SETS)
