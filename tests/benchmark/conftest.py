"""Fixtures the benchmark tests share."""
import pytest


@pytest.fixture(scope="session")
def gennbv_house_built():
    """The houses the jobs here score (the first two of the gennbv track), built into this
    session's target store first: the tests time the service's limits, not a first build of a
    house, which can take longer than TIME_LIMIT on a busy machine."""
    from benchmark.tracks import track_episodes
    from scanrl.target_store import prepare

    (group,) = track_episodes("gennbv", max_houses=2)
    prepare(list(group.houses), group.env, workers=1, progress=False)
