"""The Houses3K view-planning benchmark (not built yet; see the open issues)."""
