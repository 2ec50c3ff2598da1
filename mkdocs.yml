site_name: Houses3K + Scan-RL
site_description: Procedural Houses3K, the Scan-RL next-best-view environment and agents, and a benchmark.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Dataset:
      - Generator and dataset format: generator.md
      - Shapes beyond houses: shapes.md
      - Texture QC: qc.md
  - Scan-RL:
      - The environment: env.md
      - Agents and training: agents.md
      - Plan views for your mesh: plan.md
  - Benchmark:
      - Protocol and metrics: benchmark.md
      - Results: benchmark-results.md
      - Leaderboard: leaderboard.md
  - Running:
      - Ray: ray.md
      - Performance: performance.md
      - Reproducibility: reproducibility.md
  - Results index: results.md
  - Repository layout: layout.md
  - API reference: api.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            show_root_heading: true
            docstring_style: sphinx
            merge_init_into_class: true
            extensions:
              - docs/hooks/options.py:OptionDefaults
              - docs/hooks/options.py:SphinxRoles
exclude_docs: |
  results/**/houses/
  hooks/
validation:
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
