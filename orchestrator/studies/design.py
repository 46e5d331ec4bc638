"""``amb-cosim design``: a machine's controller design from its data, written as its ``design``
file (an export-controller ``.toml``: the design and its ``[export]`` settings).

The method is machine.toml ``[design] method``:

* ``two_loop_mixsyn``: Resnik's inner loop (``[inner_loops.<inner>]``) and an H-infinity outer
  loop by ``mixsyn`` with the weights ``w1``, ``w2``, ``w3`` (num/den tables) on the nominal
  plant (``[design] k`` over the plant data): u = -(K_inf + K_inner) y, see
  :mod:`components.controllers.mixed_sensitivity`.
* ``robust_pd``: a multivariable PD u = -(Kp + Kd s / (tau s + 1)) y from the plant inputs
  ``controls`` to its outputs ``measurements``, robust over the plants at ``k_grid`` (the slowest
  decay rate over them maximized, :mod:`components.controllers.multi_model`).
* ``acker``: a sampled-data state feedback u(kT) = -k' x(kT) placing the eigenvalues
  ``poles`` ([re, im] pairs) of the plant discretized at ``sample_period`` T (zero-order hold)
  with ``control.acker`` (Ackermann's formula k' = e' P(A), Eq 11), for the plant parameters of
  ``[design.plant]`` over the plant data.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...components.controllers.mixed_sensitivity import factored_tf, two_loop_design
from ...components.controllers.multi_model import RobustPd, robust_pd
from ...components.plants.definitions import definition
from ...models import Machine


def _matrix(M) -> str:
    M = np.atleast_2d(np.asarray(M, float))
    return "[\n" + "".join("  [" + ", ".join(repr(float(x)) for x in r) + "],\n" for r in M) + "]"


def plant_model(m: Machine, **values):
    """The machine's ``lti_plant`` model with ``values`` over its data's parameters."""
    data = m.load("lti_plant")
    return definition(data["model"]).model({**data["parameters"], **values})


def plant_ss(m: Machine, **values):
    """The machine's plant (``values`` over its parameters) as a StateSpace with its named inputs
    and outputs."""
    import control

    model = plant_model(m, **values)
    return control.ss(
        model.A,
        model.B,
        model.C,
        model.D,
        inputs=[p.name for p in model.inputs],
        outputs=[p.name for p in model.outputs],
    )


def siso(model, u: str, y: str):
    """The transfer path u -> y of an :class:`LtiPlantModel` as a python-control StateSpace."""
    import control

    i = [p.name for p in model.inputs].index(u)
    o = [p.name for p in model.outputs].index(y)
    return control.ss(*mimo_path(model, [u], [y]), model.D[[o], [i]])


def inner_loop(m: Machine, name: str):
    """K_inner ``name`` of machine.toml ``[inner_loops]`` as a TransferFunction."""
    loops = m.section("inner_loops")
    if name not in loops:
        raise ValueError(f"no [inner_loops.{name}] in {m.folder / 'machine.toml'} (there: {', '.join(loops)})")
    d = loops[name]
    return factored_tf(d["gain"], d["num"], d["den"])


def _weight(d: dict):
    import control

    return control.tf(d["num"], d["den"])


def two_loop(m: Machine):
    """The two-loop design of ``m`` (see :func:`two_loop_design`)."""
    s = m.section("design")
    plant = siso(plant_model(m, k=s["k"]), "u", "y")
    return two_loop_design(plant, inner_loop(m, s["inner"]), _weight(s["w1"]), _weight(s["w2"]), _weight(s["w3"]))


def mimo_path(model, inputs: list[str], outputs: list[str]):
    """(A, B, C) of an :class:`LtiPlantModel` from the named inputs to the named outputs."""
    i = [[p.name for p in model.inputs].index(n) for n in inputs]
    o = [[p.name for p in model.outputs].index(n) for n in outputs]
    return model.A, model.B[:, i], model.C[o, :]


def robust_pd_design(m: Machine) -> RobustPd:
    """The ``robust_pd`` design of ``m`` (see the module docstring)."""
    s = m.section("design")
    plants = [mimo_path(plant_model(m, k=k), s["controls"], s["measurements"]) for k in s["k_grid"]]
    return robust_pd(plants, s["tau"], s["trials"], s["seed"])


def acker_gains(m: Machine) -> np.ndarray:
    """k' of the ``acker`` method (see the module docstring)."""
    import control
    from scipy.signal import cont2discrete

    s = m.section("design")
    model = plant_model(m, **s.get("plant", {}))
    Ad, Bd, *_ = cont2discrete((model.A, model.B, model.C, model.D), s["sample_period"], method="zoh")
    poles = [complex(re, im) for re, im in s["poles"]]
    return np.asarray(control.acker(Ad, Bd, poles), float).ravel()


def design(m: Machine, out: Path | str | None = None) -> dict:
    """Design for machine ``m`` and write ``out`` (default: the machine's design file); returns
    the figures of the design and the file."""
    s = m.section("design")
    if not s:
        raise ValueError(
            f"{m.folder / 'machine.toml'} has no [design] table; `amb-cosim design` designs a controller "
            "from one (method = two_loop_mixsyn, robust_pd or acker; models/wie_bernstein, models/msd and models/ackermann have one)"
        )
    method = s.get("method")
    out = Path(out) if out else m.folder / Path(m.settings.get("data", {}).get("design", "design.toml")).name
    if method == "two_loop_mixsyn":
        d = two_loop(m)
        K = d.controller()
        head = (
            f"# Two-loop controller u = -(K_inf + K_inner) y (Resnik 1991, Fig 3.3), designed by `amb-cosim design`\n"
            f"# from machine.toml [design]: K_inner = [inner_loops.{s['inner']}], K_inf by mixsyn on its inner\n"
            f"# closed loop at k = {s['k']}. Continuous; the FMU samples it at [export] Ts.\n"
            f"gamma = {d.gamma!r}      # H-infinity norm of the weighted closed loop (Eq 3.2)\n"
        )
        body = f"[ss]\nA = {_matrix(K.A)}\nB = {_matrix(K.B)}\nC = {_matrix(K.C)}\nD = {_matrix(K.D)}\n"
        export = (
            f'[export]\nTs = {s["sample_period"]!r}\nmethod = "{s["discretization"]}"\ninputs = ["y"]\n'
            f'outputs = ["u"]\ninput_unit = "m"\noutput_unit = "N"\n'
            f'description = "two-loop H-infinity controller u = -(K_inf + K_inner) y, {m.name}"\n'
        )
        figures = {"gamma": d.gamma, "states": K.nstates}
    elif method == "robust_pd":
        d = robust_pd_design(m)
        A, B, C, D = d.matrices()
        head = (
            f"# Robust multivariable PD u = -(Kp + Kd s / (tau s + 1)) y, designed by `amb-cosim design` from\n"
            f"# machine.toml [design]: the slowest decay rate over the plants at k = {s['k_grid']} maximized.\n"
            f"abscissa = {d.abscissa!r}   # [1/s] max Re of the closed-loop poles over those plants\n"
            f"Kp = {_matrix(d.Kp)}\nKd = {_matrix(d.Kd)}\ntau = {d.tau!r}\n"
        )
        body = f"[ss]\nA = {_matrix(A)}\nB = {_matrix(B)}\nC = {_matrix(C)}\nD = {_matrix(D)}\n"
        units = [next(p.unit for p in plant_model(m).outputs if p.name == n) for n in s["measurements"]]
        export = (
            f'[export]\nTs = {s["sample_period"]!r}\nmethod = "{s["discretization"]}"\n'
            f"inputs = {json.dumps(s['measurements'])}\noutputs = {json.dumps(s['controls'])}\n"
            f'input_unit = {json.dumps(units)}\noutput_unit = "N"\n'
            f'description = "robust PD u = -(Kp + Kd s / (tau s + 1)) y, {m.name}"\n'
        )
        figures = {"abscissa": d.abscissa}
    elif method == "acker":
        k = acker_gains(m)
        states = [p.name for p in plant_model(m).states]
        head = (
            f"# Sampled-data state feedback u(kT) = -k' x(kT) (Ackermann 1979, Eq 43), designed by `amb-cosim\n"
            f"# design` from machine.toml [design]: the eigenvalues {s['poles']} placed by Eq 11.\n"
        )
        body = f"[state_feedback]\nK = {_matrix(k)}\n"
        units = [p.unit for p in plant_model(m).states]
        export = (
            f'[export]\nTs = {s["sample_period"]!r}\nmethod = "zoh"\ninputs = {json.dumps(states)}\n'
            f'outputs = ["u"]\ninput_unit = {json.dumps(units)}\noutput_unit = "N"\n'
            f'description = "state feedback u = -K x sampled at T, {m.name}"\n'
        )
        figures = {"k": k.tolist()}
    else:
        raise ValueError(
            f"{m.folder / 'machine.toml'}: [design] method must be two_loop_mixsyn, robust_pd or acker, got {method!r}"
        )
    out.write_text(head + body + export)
    return {**figures, "method": method, "file": out}
