"""Ground-truth points as a binary little-endian PLY with normals (float32, metres)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from groundwork.atomic import write_bytes


def ply_bytes(points: np.ndarray, normals: np.ndarray, comment: str) -> bytes:
    n = len(points)
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"comment {comment}\n"
              f"element vertex {n}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\nend_header\n")
    body = np.hstack([points, normals]).astype("<f4").tobytes()
    return header.encode("ascii") + body


def write_ply(path: Path, points: np.ndarray, normals: np.ndarray, comment: str) -> Path:
    write_bytes(path, ply_bytes(points, normals, comment))
    return path


def read_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a PLY written by :func:`write_ply`: (points, normals) float32. Raises ValueError
    naming the file if it is not one."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise ValueError(f"{path}: not a PLY file")
    header = data[:end].decode("ascii", "replace")
    if "binary_little_endian" not in header:
        raise ValueError(f"{path}: expected a binary little-endian PLY")
    n = next((int(line.split()[-1]) for line in header.splitlines() if line.startswith("element vertex")), -1)
    body = data[end + len(b"end_header\n"):]
    if n < 0 or len(body) != n * 24:
        raise ValueError(f"{path}: truncated or malformed ({len(body)} bytes of data for {n} points)")
    arr = np.frombuffer(body, dtype="<f4").reshape(n, 6)
    return arr[:, :3].copy(), arr[:, 3:].copy()
