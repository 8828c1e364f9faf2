# python -m mkdocs build --strict   (CI builds it; `python -m mkdocs serve` for a local preview)
site_name: optics-twin
site_description: A ray-tracing digital twin of optical beamlines, with agents that align them.
docs_dir: docs
site_dir: site
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Tutorials:
      - Trace a beamline: tutorials/01_trace_a_beamline.ipynb
      - Distil a surrogate: tutorials/02_distil_a_surrogate.ipynb
      - Train and watch an agent: tutorials/03_train_and_watch_an_agent.ipynb
      - The results table: tutorials/04_results_table.ipynb
  - How-to:
      - Your own beamline: beamline-yaml.md
      - Calibrate to measurements: calibration.md
      - Align with Bluesky: beamline-use.md
      - Sweeps on Ray: sweeps.md
  - Explanation:
      - Physics: physics.md
      - system1 and system2: beamlines.md
      - The environment: environment.md
      - Backends: backends.md
      - The agents: agents.md
      - Benchmarks: benchmark.md
      - Sim-to-real: sim2real.md
      - Performance: performance.md
  - Reference:
      - API: reference/api.md
      - Experiments: experiments.md
      - Changelog: changelog.md
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 3
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
