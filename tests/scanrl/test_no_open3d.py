"""The env on the rasteriser needs no open3d (a GPU machine without it can run it): a fresh
interpreter that cannot import open3d steps an episode and imports the training module, and only
a ray cast asks for open3d."""
import subprocess
import sys

SCRIPT = r"""
import sys
sys.modules["open3d"] = None        # any import of open3d now raises ImportError
import numpy as np
from scanrl.env import ScanEnv
env = ScanEnv(house="BAT1_SETA_HOUSE3", renderer="raster", max_steps=3)
obs, info = env.reset(seed=0)
for a in (0, 5, 2):
    obs, r, term, trunc, info = env.step(a)
assert obs.shape == (6, 84, 84) and info["coverage"] > 0
try:
    env.target.scene.cast(np.zeros((1, 6), dtype=np.float32))
except ImportError:
    print("RAYS NEED OPEN3D")
import scanrl.agents.train  # noqa: F401  (the training loop's module imports too)
print("OK", info["coverage"])
"""


def test_a_raster_episode_runs_without_open3d():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "OK" in out.stdout and "RAYS NEED OPEN3D" in out.stdout   # and ray casting still loads it
