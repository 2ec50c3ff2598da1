"""Exporters: each takes an in-memory :class:`houses3k.builder.House` and writes atomically."""
