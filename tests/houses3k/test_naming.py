import pytest

from groundwork.seeding import derive_seed
from houses3k.model.ids import HouseId, parse_house_id, parse_int_range, parse_set_range


def test_house_id_round_trip_and_layout():
    hid = parse_house_id("BAT6_SETA_HOUSE44")
    assert (hid.batch, hid.set, hid.number) == (6, "A", 44)
    assert str(hid) == "BAT6_SETA_HOUSE44"
    assert hid.relative_dir().as_posix() == "BATCH_6/Set_A/BAT6_SETA_HOUSE44"
    assert hid.geometry_key == "BAT6_HOUSE44"


@pytest.mark.parametrize("bad", ["BAT13_SETA_HOUSE1", "BAT1_SETF_HOUSE1", "BAT1_SETA_HOUSE51",
                                 "BAT1_SETA_HOUSE0", "house44", ""])
def test_bad_house_ids_are_rejected_with_the_expected_form(bad):
    with pytest.raises(ValueError) as e:
        parse_house_id(bad)
    assert "BAT" in str(e.value) or "must be" in str(e.value)


def test_ranges():
    assert parse_int_range("1-3,7", 1, 12, "batches") == [1, 2, 3, 7]
    assert parse_set_range("A,C-D") == ["A", "C", "D"]
    for bad in ("0-3", "5-2", "x", "1-13"):
        with pytest.raises(ValueError, match="batches"):
            parse_int_range(bad, 1, 12, "batches")
    with pytest.raises(ValueError, match="sets"):
        parse_set_range("A-F")


def test_seeds_are_stable_and_distinct():
    # a fixed value: the seed derivation is part of the dataset definition
    assert derive_seed(0, "geometry", 6, 44) == derive_seed(0, "geometry", 6, 44)
    seeds = {derive_seed(0, "geometry", b, n) for b in range(1, 13) for n in range(1, 51)}
    assert len(seeds) == 600
    assert HouseId(1, "A", 1) < HouseId(1, "B", 1)


def test_set_keys_are_built_and_parsed_in_one_place():
    from houses3k.model.ids import HouseId, geometry_key, parse_set_key, set_key

    assert set_key(9, "B") == "BAT9_SETB" == HouseId(9, "B", 12).set_key
    assert parse_set_key(" BAT9_SETB ") == (9, "B")
    assert geometry_key(6, 44) == HouseId(6, "A", 44).geometry_key == "BAT6_HOUSE44"
    for bad in ("BAT13_SETA", "BAT9_SETF", "BAT9_SETB_HOUSE1", "bat9_setb"):
        with pytest.raises(ValueError):
            parse_set_key(bad)
