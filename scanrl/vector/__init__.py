"""Vector envs: :class:`ScanVecEnv` steps n envs in one process, :class:`ShardedScanVecEnv` splits
them over processes, :class:`RayScanVecEnv` over Ray actors (:class:`ShardedVecEnv`, the two's
contract). All follow Gymnasium's vector conventions (autoreset on the next step; infos as arrays
over the envs with ``_key`` masks)."""
from scanrl.vector.actors import RayScanVecEnv
from scanrl.vector.inprocess import ScanVecEnv
from scanrl.vector.sharded import ShardedScanVecEnv
from scanrl.vector.shards import ShardedVecEnv

__all__ = ["RayScanVecEnv", "ScanVecEnv", "ShardedScanVecEnv", "ShardedVecEnv"]
