import os
import shutil

import pytest

from houses3k.dataset import GenerateConfig, generate
from houses3k.model.vocabulary import DEFAULT_MODULES_DIR, load_vocabulary


@pytest.fixture(scope="session", autouse=True)
def target_store(tmp_path_factory):
    """Built targets go to a store of this session's, never to the user's ~/.cache."""
    root = tmp_path_factory.mktemp("scanrl_cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("SCANRL_CACHE", str(root))
    yield root / "targets"
    mp.undo()


@pytest.fixture(scope="session")
def vocab():
    return load_vocabulary()


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """Two geometries (batches 1 and 6, house 44) in sets A and B, all formats."""
    out = tmp_path_factory.mktemp("dataset")
    manifest = generate(GenerateConfig(out=out, batches="1,6", sets="A-B", houses="44", workers=1,
                                       progress=False))
    return out, manifest


@pytest.fixture()
def modules_copy(tmp_path):
    """A writable copy of assets/modules to break."""
    dst = tmp_path / "modules"
    shutil.copytree(DEFAULT_MODULES_DIR, dst)
    return dst


# hypothesis: "ci" (the default) draws the default number of examples, derandomized so that a
# run is the same run on every machine; "fuzz" (make fuzz) draws many more, from fresh randomness
from hypothesis import HealthCheck, settings  # noqa: E402

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", max_examples=1000, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
