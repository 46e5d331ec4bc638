"""Package layout: the top-level rooms are installed under one import namespace ``amb_cosim``.

``models/``, ``components/``, ``fmus/`` and ``orchestrator/`` become ``amb_cosim.models``,
``amb_cosim.components``, ... (setuptools' package-dir mapping). Their subpackages are found
automatically; everything else (metadata, dependencies) is in pyproject.toml.
"""

from setuptools import find_packages, setup

ROOMS = ("models", "components", "fmus", "orchestrator")

setup(
    packages=[f"amb_cosim.{p}" for p in find_packages(include=[f"{r}*" for r in ROOMS] + [f"{r}.*" for r in ROOMS])],
    package_dir={"amb_cosim": "."},
    package_data={
        "amb_cosim.models": ["*/*.toml", "*/*.ssd", "*/*.csv", "*/sweeps/*.toml", "*/tuning/*.toml"],
        "amb_cosim.fmus": ["native/*.c", "native/*.h"],
        "amb_cosim.orchestrator.engine.step": ["fastpath.c"],
    },
)
