site_name: nfgrip
site_description: Neurofuzzy grip control from declarative rule-base files
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - attr_list
  - pymdownx.superfences
  - pymdownx.details
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
exclude_docs: |
  generate.py
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Reproduce Figure 5.11 step by step: tutorials/reproduce-figure-5-11.md
      - Write and train your own rule base: tutorials/own-rule-base.md
      - Run a study on Ray: tutorials/study-on-ray.md
  - Commands:
      - Overview: commands/index.md
      - validate: commands/validate.md
      - eval: commands/eval.md
      - simulate: commands/simulate.md
      - data record and train: commands/train.md
      - compare: commands/compare.md
      - reproduce: commands/reproduce.md
      - study: commands/study.md
      - sweep: commands/sweep.md
      - calibrate: commands/calibrate.md
      - table export and export fll: commands/table-export.md
      - plot: commands/plot.md
      - mdp solve: commands/mdp.md
      - schema: commands/schema.md
  - File formats:
      - Overview: formats/index.md
      - rulebase: formats/rulebase.md
      - scenario: formats/scenario.md
      - training: formats/training.md
      - mdp: formats/mdp.md
      - hierarchy and limiter: formats/controllers.md
      - sweep: formats/sweep.md
      - study: formats/study.md
      - experiment: formats/experiment.md
      - Demonstration CSV: formats/demonstrations.md
  - The physical model: physical-model.md
  - The MuJoCo plant: mujoco.md
  - The verdicts on both plants: two-plants.md
  - The learners:
      - Overview: learners/index.md
      - Supervised learning: learners/supervised.md
      - On-line learning (GARIC, hybrid): learners/online.md
      - Section 5.6 controllers: learners/section-5-6.md
      - Deep-RL baseline (PPO): learners/ppo.md
  - Results:
      - Reproduction: results.md
      - Measured on the plant: measured.md
      - Learning studies: studies.md
  - Limits: limits.md
  - Reproducibility: reproducibility.md
  - Performance: performance.md
  - Python and Gymnasium: python.md
  - Development and testing: development.md
  - Changelog: changelog.md
