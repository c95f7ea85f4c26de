site_name: d2cbrl
site_description: >-
  D²CBRL-DQN — distributed case-based reasoning + DQN for decentralized multi-agent
  reinforcement learning under distributional shift, with its baselines, its environment and
  a reproduction of the paper's experiments.
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

nav:
  - Home: index.md
  - Usage: usage.md
  - Design: design.md
  - Environments: environments.md
  - Results:
      - results/index.md
      - Paper profile:
          - Status: results/paper-profile.md
          - "Experiment 1 (Tables I–II)": results/exp1.md
          - "Experiment 2 (Fig. 5)": results/exp2.md
          - "Experiment 3 (Fig. 6)": results/exp3.md
      - Quick profile:
          - Status: results/quick-profile.md
          - Experiment 1 and the readings: results/readings.md
          - Which sharing helps: results/exp-sharing.md
          - Unreliable radios: results/exp-comm.md
          - Bounded memories: results/exp-memory.md
          - Team size: results/exp-scale.md
          - Kinds of shift: results/exp-shifts.md
          - Distrust on collision: results/exp-on-collision.md
          - POGEMA maps: results/exp-pogema.md
  - Benchmarks: benchmarks.md
  - API reference: api.md

# The page templates are sources, not pages; docs/*.py are scripts (view_aliasing.py) and the
# build's hook.
exclude_docs: |
  .*
  /templates/
  *.py

hooks:
  - docs/hooks/report_figures.py

markdown_extensions:
  - attr_list  # explicit heading anchors: ## Retrieval {#retrieval}
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            heading_level: 2

validation:
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
