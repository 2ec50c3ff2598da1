"""Vector envs: :class:`ScanVecEnv` steps n envs in one process, :class:`ShardedScanVecEnv` splits
them over processes. Both follow Gymnasium's vector conventions (autoreset on the next step; infos
as arrays over the envs with ``_key`` masks)."""
from scanrl.vector.inprocess import ScanVecEnv
from scanrl.vector.sharded import ShardedScanVecEnv

__all__ = ["ScanVecEnv", "ShardedScanVecEnv"]
