"""pythonfmu slave classes; importable only inside a built FMU (see fmus/packaging/bundle.py)."""
