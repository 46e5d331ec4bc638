"""Speed of the generalized Nyquist diagram computation .

The 4x4 open loop of the Lantto machine with the Eq 34 controller at 2000 frequency points,
the 4 K_out vertices of a 10 % sensor error and 180 directions:

* the hull in closed form: the symmetric 4x4 loop splits into two 2x2 blocks whose ranges
  are ellipses (what `amb-cosim analyze` uses),
* the same through the general eigen-solver path: boundary points (eigenvectors) and the
  support function (eigenvalues only),
* the structured support (Eq A16-A22) at 72 directions,

each timed (best of --repeat) after the frequency responses are computed. Usage:

    python benchmarks/nyquist_speed.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams  # noqa: E402
from amb_cosim.components.analysis.loop import LinearLoop  # noqa: E402
from amb_cosim.components.analysis.margins import sensor_vertices  # noqa: E402
from amb_cosim.components.analysis.numerical_range import hull_of_ranges, support, symmetric_hull  # noqa: E402
from amb_cosim.components.analysis.structured import structured_support  # noqa: E402
from amb_cosim.components.controllers.position import ControllerDesign  # noqa: E402
from amb_cosim.components.rotor import RotorModel  # noqa: E402
from amb_cosim.orchestrator.cli.main import exit_after


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    loop = LinearLoop(
        RotorModel.from_dict(models.load("lantto", "rotor")),
        ActuatorParams.from_dict(models.load("lantto", "actuator")),
        ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]),
    )
    w = 2 * np.pi * np.geomspace(1, 2000, 2000)
    t0 = time.perf_counter()
    verts = np.stack([loop.open_loop(0.0, w, "input", K_out=K) for K in sensor_vertices(0.1)])
    t_resp = time.perf_counter() - t0
    t_fast = best(lambda: symmetric_hull(verts, 180), a.repeat)
    t_hull = best(lambda: hull_of_ranges(verts, 180), a.repeat)
    t_sup = best(lambda: support(verts, 180).max(axis=0), a.repeat)
    t_str = best(lambda: structured_support(verts[:, 1200:1400], 72), a.repeat)
    print(f"open-loop responses, 4 vertices x 2000 frequencies: {t_resp:.3f} s")
    print(f"hull, closed form (2x2 ellipses), 2000 x 180 x 4: {t_fast:.3f} s  (aim < 1 s)")
    print(f"hull boundary points, eigh, 2000 x 180 x 4:       {t_hull:.3f} s  (general matrices)")
    print(f"hull support function, 2000 x 180 x 4:            {t_sup:.3f} s")
    print(f"structured support, 200 x 72 x 8 blocks:          {t_str:.3f} s")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
