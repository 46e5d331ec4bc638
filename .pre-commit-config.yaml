# The checks .ci/run makes, before every commit: `pip install ".[dev]" && pre-commit install`.
# Local hooks: they run the versions pinned in pyproject.toml's dev extra, with no download.
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format
        entry: ruff format --check
        language: system
        types: [python]
      - id: ruff-check
        name: ruff check
        entry: ruff check
        language: system
        types: [python]
      - id: mypy-engine
        name: mypy (the engine)
        entry: mypy
        language: system
        pass_filenames: false
        files: ^orchestrator/engine/
