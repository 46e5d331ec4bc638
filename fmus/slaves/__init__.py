"""pythonfmu slave classes; importable only inside a built FMU (see fmus/build.py)."""
