"""Exporters: each takes an in-memory :class:`houses3k.house.House` and writes atomically."""
