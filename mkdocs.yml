# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict` (or `mkdocs serve`).
# The pages are docs/*.md, readable on their own too; the API reference is generated from the
# docstrings by mkdocstrings (docs/reference/).
site_name: saht
site_description: SGIM-SAHT, SGIM-PB, CHIME and their baselines, for developmental-robotics research
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            docstring_options:
              # saht's docstrings give types in signatures, and name a few arguments together
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - The Python API: python-api.md
  - Environments:
      - Your own: environments/your-own.md
      - The YuMi table: environments/yumi-table.md
      - The playground: environments/playground.md
      - Gymnasium: environments/gymnasium.md
      - The arm and its tools: environments/arm-tools.md
      - Remote worlds: environments/remote.md
      - A ROS 2 bridge: environments/ros2-bridge.md
  - Learners:
      - The algorithms: algorithms.md
      - CHIME: chime.md
      - The unified saht: saht.md
      - Modular goal exploration: modular.md
      - Goal-conditioned RL (sac-her): sac-her.md
  - Sweeps and reports: sweeps.md
  - The protocol of a fair comparison: protocol.md
  - Declared hypotheses: hypotheses.md
  - Design choices: design.md
  - Measured results: results.md
  - The paper's claims, tested: paper-claims.md
  - Reproducing the results: reproduce.md
  - API reference:
      - Running: reference/runs.md
      - Learners: reference/learners.md
      - Environments and spaces: reference/envs.md
      - Sweeps and reports: reference/studies.md
