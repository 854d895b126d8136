# The documentation site: `pip install -e '.[docs]' && mkdocs serve` (or `mkdocs build`, into site/).
site_name: prosthetic-grasp
site_description: A prosthetic hand learns to grasp in MuJoCo - SAC guided by a scripted expert, and a benchmark
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    primary: indigo
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Benchmark:
      - Scoring a controller: benchmark.md
      - The tasks: tasks.md
      - Leaderboard: leaderboard.md
  - What it achieves: results.md
  - Differences from the paper: differences.md
  - Bringing a hand: hands.md
  - Bringing objects: objects.md
  - Speed: benchmarks.md
  - Dependencies: dependencies.md
  - Notebook: notebook/README.md
  - API reference: api.md
exclude_docs: |
  data/
not_in_nav: |
  notebook/*.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: google
            members_order: source
