"""Model data (numbers only): machines, rotors, actuators, controller designs, systems, runs.

Each machine is a folder of TOML files whose comments name the source equation or table of
every number. This module only locates and reads them.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

DATA = Path(__file__).resolve().parent


def path(*parts: str) -> Path:
    """Path of a file inside the model data folder, e.g. ``path("lantto", "rotor.toml")``."""
    return DATA.joinpath(*parts)


def load(machine: str, name: str) -> dict:
    """Read ``models/<machine>/<name>.toml`` into a plain dict."""
    with open(path(machine, f"{name}.toml"), "rb") as f:
        return tomllib.load(f)
