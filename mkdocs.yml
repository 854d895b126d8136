# The documentation site: `pip install -e '.[docs]' && mkdocs serve` (or `mkdocs build`, into site/).
site_name: prosthetic-grasp
site_description: A prosthetic hand learns to grasp in MuJoCo - SAC guided by a scripted expert, and a benchmark
repo_url: https://github.com/prosthetic-grasp/prosthetic-grasp
docs_dir: docs
site_dir: site
nav:
  - Home: index.md
  - What it achieves: results.md
  - Benchmark tasks: benchmark.md
  - Leaderboard: leaderboard.md
  - Differences from the paper: differences.md
  - Bringing a hand: hands.md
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
