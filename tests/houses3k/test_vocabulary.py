import pytest

from houses3k.model.vocabulary import ModuleFileError, load_vocabulary


def test_vocabulary_covers_the_style_families(vocab):
    assert sorted(vocab.batches) == list(range(1, 13))
    shapes = {r["shape"] for r in vocab.roofs.values()}
    assert {"gable", "hip", "flat", "shed", "mansard", "gambrel", "pyramid"} <= shapes
    assert {"rectangular", "l_shape", "t_shape", "u_shape", "split_level", "garage_wing", "tower"} <= set(
        vocab.structures
    )
    assert any(w["bay"] for w in vocab.windows.values()) and any(w["shutters"] for w in vocab.windows.values())
    assert any(d["garage"] for d in vocab.doors.values()) and any(d["leaves"] == 2 for d in vocab.doors.values())


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_bad_value_names_file_key_and_problem(modules_copy):
    _edit(modules_copy / "windows.toml", "width_m = [0.8, 1.1]", "width_m = [1.1, 0.8]")
    with pytest.raises(ModuleFileError) as e:
        load_vocabulary(modules_copy)
    msg = str(e.value)
    assert "windows.toml" in msg and "[sash].width_m" in msg and "min <= max" in msg


def test_broken_toml_syntax_names_the_file(modules_copy):
    (modules_copy / "roofs.toml").write_text("[gable\nshape = 'gable'\n")
    with pytest.raises(ModuleFileError, match=r"roofs\.toml: not valid TOML"):
        load_vocabulary(modules_copy)


def test_unknown_reference_in_a_batch(modules_copy):
    _edit(modules_copy / "batches.toml", "roofs = { gable = 2, hip = 2 }", "roofs = { gable = 2, dome = 2 }")
    with pytest.raises(ModuleFileError, match=r"batches\.toml: \[1\]\.roofs: unknown module 'dome'"):
        load_vocabulary(modules_copy)


def test_unknown_key_and_missing_file(modules_copy):
    _edit(modules_copy / "doors.toml", "leaves = 1\n", "leaves = 1\nknob = true\n")
    with pytest.raises(ModuleFileError, match=r"doors\.toml: \[panel\]: unknown key 'knob'"):
        load_vocabulary(modules_copy)
    (modules_copy / "doors.toml").unlink()
    with pytest.raises(ModuleFileError, match=r"doors\.toml: module file is missing"):
        load_vocabulary(modules_copy)


def test_bad_paint_colour(modules_copy):
    _edit(modules_copy / "paints.toml", 'accent = "#c9bfae"', 'accent = "beige"')
    with pytest.raises(ModuleFileError, match=r"paints\.toml: \[wall\.red_brick\]\.accent: expected a colour"):
        load_vocabulary(modules_copy)


def test_complex_parts_are_validated_and_optional_in_a_batch(modules_copy):
    from houses3k.model.vocabulary import _load_cached

    def load():
        _load_cached.cache_clear()   # the same directory, edited in between
        return load_vocabulary(modules_copy)

    _edit(modules_copy / "batches.toml", "carports = { none = 1, carport = 1, double_carport = 1 }",
          "carports = { none = 1, lean_to = 1 }")
    with pytest.raises(ModuleFileError, match=r"batches\.toml: \[7\]\.carports: unknown module 'lean_to'"):
        load()
    _edit(modules_copy / "batches.toml", "carports = { none = 1, lean_to = 1 }", "")
    assert load().batches[7]["carports"] == {"none": 1.0}   # left out: none
    _edit(modules_copy / "jetties.toml", "projection_m = [0.6, 0.9]", "projection_m = [0.9, 0.6]")
    with pytest.raises(ModuleFileError, match=r"jetties\.toml: \[jetty\]\.projection_m"):
        load()
    _edit(modules_copy / "jetties.toml", "projection_m = [0.9, 0.6]", "projection_m = [0.6, 0.9]")
    _edit(modules_copy / "porches.toml", '\nwrap = "either"', '\nwrap = "both"')
    with pytest.raises(ModuleFileError, match=r"porches\.toml: \[veranda\]\.wrap: expected one of either, right"):
        load()
