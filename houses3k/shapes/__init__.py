"""Non-house solids for training and scoring planners beyond Houses3K: seeded, watertight, one
body each, from the families of :mod:`houses3k.shapes.families` (:mod:`houses3k.shapes.shape`
builds one, :mod:`houses3k.shapes.collection` writes a seeded set with its manifest)."""
