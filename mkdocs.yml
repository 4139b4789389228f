site_name: dsm-jax
site_description: The differentiable drone strike model (DSM) in JAX
docs_dir: docs
# Built into /tmp by CI (.ci/run); a local `mkdocs build` writes site/ (ignored by git).
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - The model: model.md
  - Files:
      - Model input files: input-files.md
      - Curve files: curve-files.md
  - Command line: cli.md
  - Studies:
      - Calibration: calibration.md
      - Sweeps: sweeps.md
      - Sensitivities: sensitivity.md
  - Notebooks: notebooks/README.md
  - Performance: performance.md
  - Benchmarks: benchmarks.md
  - API reference:
      - api/index.md
      - Simulation: api/simulation.md
      - Model: api/model.md
      - Input files: api/input-files.md
      - Classification: api/classification.md
      - Reference curves: api/curves.md
      - Calibration: api/calibration.md
      - Sweeps: api/sweeps.md
      - Sensitivity and design: api/sensitivity.md
      - Errors and warnings: api/errors.md

# docs/notebooks is a link to ../notebooks: the executed notebooks are rendered with their
# stored outputs (never re-executed here); their percent-format sources are not pages.
exclude_docs: |
  notebooks/src/
  notebooks/*.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          options:
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            docstring_style: google
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]
            # Docstrings write [`simulate`][]: resolve such short names from the
            # docstring's own scope outwards (module, package, dsm_jax).
            scoped_crossrefs: true
            # dsm_jax exports its API lazily (a module __getattr__), which static analysis
            # cannot follow: import the package and inspect it.
            force_inspection: true
  - mkdocs-jupyter:
      execute: false
      include_source: false
      cache: false
