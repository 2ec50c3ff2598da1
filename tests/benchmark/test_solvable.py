"""Every batch stays solvable: fusing every pose of the discrete grid (the most any policy can
see) covers more than the batch's terminal coverage plus one point, on a house of every batch."""
import pytest

from benchmark.protocol import Protocol
from benchmark.splits import load_split
from scanrl.env import ScanEnv
from scanrl.experiments.compute import best_reachable_coverage


@pytest.mark.slow
@pytest.mark.parametrize("batch", range(1, 13))
def test_fusing_every_grid_pose_passes_the_terminal_coverage(batch):
    protocol = Protocol()
    cfg = protocol.env_config("geometry", batch)
    house = load_split("geometry", batch).test[0]
    best = best_reachable_coverage(ScanEnv(house=house, config=cfg))
    assert best >= cfg.terminal_coverage + 0.01, f"{house}: {100 * best:.1f}% reachable"
