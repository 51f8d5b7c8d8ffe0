site_name: vbi_env
site_description: Vehicle-bridge interaction simulation, gymnasium environments and worst-case crossing search
repo_name: vbi_env
docs_dir: docs
strict: true

theme:
  name: material
  font: false              # no Google fonts: the site builds and reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

hooks:
  - docs/_hooks/gen.py     # CLI, scenario, vehicle-file, env and verification pages from the code

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 2
            members_order: source
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

exclude_docs: |
  _hooks/
  data/

nav:
  - Home: index.md
  - Install: install.md
  - Quick start: quickstart.md
  - Tutorials:
      - Your own beam bridge: tutorials/own-beam.md
      - Modes from an FE program: tutorials/modal-import.md
      - Your own vehicle: tutorials/own-vehicle.md
      - Rough roads and Monte Carlo: tutorials/rough-roads.md
      - Worst-case search: tutorials/worst-case-search.md
      - Closed-loop RL: tutorials/closed-loop-rl.md
      - Inspecting a crossing in rerun: tutorials/rerun.md
      - Bridges from OpenSees: tutorials/opensees.md
      - Damage, bearings and Rayleigh damping: tutorials/damage-and-bearings.md
      - The vehicle library: tutorials/vehicle-library.md
      - Drive-by monitoring: tutorials/drive-by.md
  - User guide:
      - Scenario format: reference/scenario.md
      - Vehicle file format: reference/vehicle-file.md
      - Command line: reference/cli.md
      - Outputs: guide/outputs.md
      - Errors and exit codes: guide/errors.md
      - Built-in vehicles and bridges: guide/builtins.md
      - Packaged scenarios: guide/scenarios.md
      - Large batches on a GPU: guide/gpu.md
  - Environments:
      - Crossing-v0: envs/crossing.md
      - ScenarioSearch-v0: envs/scenario-search.md
      - Native vector env: envs/vector.md
      - Benchmark task: envs/benchmark.md
  - Theory:
      - The model: theory/model.md
      - Residual flexibility: theory/residual.md
      - Suspension friction: theory/friction.md
      - Longitudinal dynamics: theory/longitudinal.md
      - Tyre envelopment: theory/envelopment.md
      - DAF and peak: theory/daf-peak.md
      - Bridges: theory/bridges.md
  - Verification: verification.md
  - Studies:
      - Monte Carlo on the Åsvej plate: studies/monte-carlo.md
      - Platoons: studies/platoons.md
      - Braking: studies/braking.md
      - Closed loop: studies/closed-loop.md
      - Search methods vs the certified optimum: studies/search-methods.md
      - Certification and screening: studies/certification.md
      - Speed sweep: studies/speed-sweep.md
      - The friction law and the published results: studies/friction-law.md
  - Performance: performance.md
  - Design: design.md
  - API reference: api.md
  - Changelog: changelog.md
  - Citing: citing.md
  - References: references.md
