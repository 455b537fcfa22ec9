site_name: afsmc-gym
site_description: The two-link arm tracking benchmark of the DAFSMC paper, for control and RL side by side.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The environment:
      - The task: environment.md
      - Using it: env-usage.md
  - The paper:
      - Overview: paper.md
      - Controllers and readings: readings.md
      - Reproduction: reproduction.md
      - The fitted bound: fit.md
      - The same numbers on every machine: reproducibility.md
  - Model-based references: references.md
  - RL agents:
      - Agents: rl.md
      - Residual RL: residual.md
  - Robustness:
      - Guide: robustness-guide.md
      - Robustness study: robustness.md
      - Leaderboard guide: leaderboard-guide.md
      - Leaderboard: leaderboard.md
      - Protocol: protocol.md
  - The IAE-ISV front: front.md
  - Distributed runs: distributed.md
  - Performance: performance.md
  - Bad input: errors.md
  - Layout of the code: layout.md
  - API reference:
      - Environments: api/envs.md
      - Controllers: api/controllers.md
      - Engine (sim): api/sim.md
      - Paper app: api/paper.md
      - Robustness app: api/robustness.md
      - Agents: api/agents.md
  - Changelog: changelog.md
