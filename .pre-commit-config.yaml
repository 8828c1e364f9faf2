# pre-commit install   (once per clone; then these run on every commit; `pre-commit run --all-files` runs them all)
# Local hooks with their tools pinned from PyPI: nothing is fetched from GitHub.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --fix
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, jupyter]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, jupyter]
      - id: nbstripout
        name: nbstripout (notebooks are committed without outputs)
        entry: nbstripout
        language: python
        additional_dependencies: ["nbstripout==0.9.1"]
        files: \.ipynb$
      - id: check-added-large-files
        name: no file over 2 MB (checkpoints/manifest.yaml lists the shipped artefacts)
        entry: check-added-large-files --maxkb=2000
        language: python
        additional_dependencies: ["pre-commit-hooks==6.0.0"]
      - id: check-yaml
        name: check yaml
        entry: check-yaml
        language: python
        additional_dependencies: ["pre-commit-hooks==6.0.0"]
        types: [yaml]
