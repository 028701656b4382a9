# The documentation site: `pip install ".[docs]"`, then `mkdocs serve` (or `mkdocs build --strict`, as CI does).
site_name: fpgym
site_description: Gymnasium environments of robot contact tasks with classical force/position expert policies
repo_name: fpgym
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  README.md

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Glossary: glossary.md
  - "Extras and messages": extras.md
  - The environments:
      - PumaPolish-v0: puma_polish.md
      - Irb140Polish-v0: irb140.md
      - Deburring and insertion: deburr_insert.md
      - Curved polishing: curved.md
      - Composition (robot × task): composition.md
      - Tasks and the scorecard: scorecard.md
      - Randomisation: randomisation.md
      - The plant: plant.md
      - The robots: robots.md
  - The experts:
      - The torque-split expert: puma_expert.md
      - "Theory: torque-split control": torque_split.md
      - "Sensorless: a momentum observer": observer.md
      - "Theory: position-based force/moment control": position_force.md
  - Evaluation:
      - Scorecard and evaluation: evaluation.md
      - The benchmark protocol: benchmark.md
      - Scale-out with Ray: scaleout.md
      - Speed: speed.md
      - Security: security.md
      - Versioned behaviour: versioning.md
  - Learning:
      - Residual learning: residual.md
      - Learning tables: learning.md
      - Demonstrations and BC: demonstrations.md
      - RL Baselines3 Zoo: zoo.md
  - Seeing it: seeing.md
  - Layout: layout.md
  - "Contributing: the test suite": contributing.md
  - API reference:
      - fpgym: api/fpgym.md
      - fpgym.env: api/env.md
      - fpgym.wrappers: api/wrappers.md
      - fpgym.eval: api/eval.md
      - fpgym.learn: api/learn.md
      - fpgym.tasks: api/tasks.md
      - fpgym.interfaces: api/interfaces.md
      - fpgym.controllers: api/controllers.md
