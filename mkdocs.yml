site_name: mjswarm
site_description: A physics-grounded MuJoCo rover-swarm benchmark for multi-agent reinforcement learning
docs_dir: docs
hooks:
  - docs/hooks.py
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - How-to: howto.md
  - Tools and interfaces: tools.md
  - The learner: learner.md
  - MuJoCo physics: mujoco.md
  - Workers, Ray, surviving runs: workers.md
  - Results: results.md
  - Results pages: reports.md
  - Lab log: lab-log.md
  - Reference:
      - Configuration: reference/config.md
      - Commands: reference/cli.md
exclude_docs: |
  hooks.py
