"""The robust-control benchmarks (Resnik 1991, Ackermann 1979) as studies on the engine: designs
from a machine folder's data, exported as controller FMUs, co-simulated over the uncertainty,
checked against the linear closed-loop prediction, written as MCAP recordings and pictures."""

import importlib

from ...models import DATA

#: name -> (module of this package with ``reproduce(machine, out, fmi, progress)`` and
#: ``format_report(results)``, the shipped machine folder)
BENCHMARKS = {
    "wie-bernstein": ("wie_bernstein", DATA / "wie_bernstein"),
    "ackermann": ("ackermann", DATA / "ackermann"),
    "lantto-hinf": ("lantto_hinf", DATA / "lantto"),
    "msd": ("msd", DATA / "msd"),
}


def benchmark(name: str):
    """(module, shipped machine folder) of the benchmark ``name``."""
    module, folder = BENCHMARKS[name]
    return importlib.import_module(f"{__name__}.{module}"), folder
