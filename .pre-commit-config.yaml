# The same linters as `make check`, run on commit (`.venv/bin/pip install pre-commit`, then
# `.venv/bin/pre-commit install`). Local hooks: they use the project's .venv and frontend
# packages, so nothing is downloaded and the versions are the ones the suite uses.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy (package and tests)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: biome
        name: biome lint (frontend)
        entry: bash -c 'cd frontend && npm run --silent lint'
        language: system
        pass_filenames: false
        files: ^frontend/
