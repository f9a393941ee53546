site_name: pidtune
site_description: A JAX-vectorised PID autotuner for robot arms (MuJoCo MJX), reproducing and extending a 2020 thesis
docs_dir: docs
site_dir: site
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
  - pymdownx.superfences
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: warn
nav:
  - Home: index.md
  - User guide:
      - Use (evaluate, sweep, train): use.md
      - Tune: tune.md
      - Stability margins: margins.md
      - Export: export.md
      - Use it from Python: api.md
      - Bring your own robot: robots.md
  - Models:
      - The plant and its controllers: plant.md
  - Results:
      - Results and studies: results.md
      - Benchmark: benchmark.md
      - History: history.md
  - Project:
      - Design: design.md
      - Tests: tests.md
      - Dependencies: dependencies.md
