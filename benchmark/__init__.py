"""The Houses3K next-best-view benchmark: versioned splits, scoring, Table 3 runs, the GenNBV
protocol and a leaderboard of submitted ONNX policies. Imports ``scanrl`` and ``houses3k``;
neither imports it."""
