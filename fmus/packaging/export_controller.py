"""Any controller design becomes an FMU: python-control ``StateSpace``/``TransferFunction``
objects, or design files (``.npz``, ``.toml``, a Python file with ``design()``).

The FMU (slave :mod:`.slaves.lti_controller`) steps the discrete realization
``x[k+1] = A x[k] + B u[k]``, ``y[k] = gain (C x[k] + D u[k])`` at the design's sample period:
a continuous design is discretized at ``Ts`` with python-control's ``sample_system`` (tustin,
zoh or foh); a discrete one keeps its own ``dt``. The outputs carry the design's own sign (a
negative-feedback controller has its minus sign in C and D), stated in the FMU's description.
"""

from __future__ import annotations

import importlib.util
import json
import re
import tomllib
import zipfile
from pathlib import Path

import numpy as np

from ...components.controllers.lti import integral_state_feedback, realize_tf
from .bundle import UNITS, build_fmu, code_sources, sources_digest

METHODS = ("tustin", "zoh", "foh")
RESERVED = {"gain", "time"}


def _ports(names, count: int, default: str, units, what: str) -> list[dict]:
    names = list(names) if names is not None else [f"{default}_{k + 1}" for k in range(count)]
    if len(names) != count:
        raise ValueError(f"{len(names)} {what} names for a design with {count} {what}s")
    units = [units] * count if isinstance(units, str) else list(units)
    if len(units) != count:
        raise ValueError(f"{len(units)} {what} units for {count} {what}s")
    for n in names:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", n) or n in RESERVED or n.startswith("u0_"):
            raise ValueError(f"{what} name {n!r} must be an identifier other than {sorted(RESERVED)} and u0_*")
    if len(set(names)) != count:
        raise ValueError(f"{what} names must be unique, got {names}")
    for u in units:
        if u and u not in UNITS:
            raise ValueError(f"unit {u!r} is not one we define (known: {', '.join(UNITS)}, or '' for none)")
    return [
        {"name": n, "unit": u, "description": f"{what} {k + 1}" + (f" [{u}]" if u else "")}
        for k, (n, u) in enumerate(zip(names, units))
    ]


def tf_to_ss(tf):
    """A state-space realization of a (MIMO) TransferFunction without slycot (python-control's
    own needs slycot for MIMO): :func:`realize_tf`, entry by entry."""
    import control

    return control.ss(*realize_tf(tf.num, tf.den), tf.dt)


def as_state_space(sys):
    """``sys`` (a python-control StateSpace or TransferFunction) as a StateSpace."""
    import control

    if isinstance(sys, control.TransferFunction):
        return tf_to_ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise ValueError(f"a design must be a python-control StateSpace or TransferFunction, got {type(sys).__name__}")
    return sys


def carried_design(fmu: Path | str) -> dict | None:
    """The design an FMU made by :func:`export_controller` carries (its design.json), or None."""
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        names = [n for n in z.namelist() if n.startswith("resources/ambx") and n.endswith("/design.json")]
        return json.loads(z.read(names[0])) if names else None


def discretize(sys, Ts: float | None = None, method: str = "tustin"):
    """The discrete StateSpace of ``sys`` (StateSpace or TransferFunction): a continuous one
    sampled at ``Ts`` [s] with ``method``; a discrete one as it is (``Ts``, if given, must equal
    its dt)."""
    import control

    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    sys = as_state_space(sys)
    if sys.isdtime(strict=True):
        if sys.dt is True:
            raise ValueError("a discrete design needs a numeric sample period dt")
        if Ts is not None and not np.isclose(Ts, sys.dt, rtol=1e-12, atol=0):
            raise ValueError(f"Ts = {Ts} differs from the discrete design's own dt = {sys.dt}")
        return sys
    if Ts is None or not Ts > 0:
        raise ValueError("a continuous design needs a positive sample period Ts to be discretized")
    return control.sample_system(sys, Ts, method=method)


def export_controller(
    sys,
    path: Path | str,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    Ts: float | None = None,
    method: str = "tustin",
    fmi: int = 2,
    input_unit="",
    output_unit="",
    steady_input: list[float] | None = None,
    description: str = "",
    name: str | None = None,
    native: bool = False,
) -> Path:
    """Write ``sys`` as a co-simulation FMU at ``path``; returns the path.

    ``inputs``/``outputs``: port names (default ``u_1..u_m`` and ``y_1..y_p``); ``input_unit``/
    ``output_unit``: one unit for all ports or one per port (our unit names, e.g. ``m``, ``A``);
    ``steady_input``: the constant input the state starts in equilibrium for (default 0: at
    rest), also the start values of the FMU's ``u0_<input>`` parameters; ``name``: the model
    identifier (default: the file name's stem); ``native``: a C FMU (of the same FMI version, no
    Python at run time, :mod:`.native_controller`) instead of the pythonfmu one, same ports and semantics.
    """
    path = Path(path)
    sys = as_state_space(sys)
    d = discretize(sys, Ts, method)
    A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (d.A, d.B, d.C, d.D))
    p, m = D.shape
    n = A.shape[0] if A.size else 0
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise ValueError("the discretized design has non-finite entries")
    ident = name or path.stem
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident):
        raise ValueError(f"model identifier {ident!r} must be a C identifier (give name=..., or rename the file)")
    u0 = [0.0] * m if steady_input is None else [float(x) for x in steady_input]
    if len(u0) != m:
        raise ValueError(f"steady_input has {len(u0)} values for {m} inputs")
    ins = _ports(inputs, m, "u", input_unit, "input")
    outs = _ports(outputs, p, "y", output_unit, "output")
    how = (
        f"continuous design discretized at Ts = {d.dt!r} s ({method})"
        if not sys.isdtime(strict=True)
        else f"discrete design, dt = {d.dt!r} s"
    )
    design = {
        "description": (description + "; " if description else "")
        + f"discrete LTI controller, {n} states, {m} inputs, {p} outputs ({how}); "
        f"outputs y = gain (C x + D u) with the design's own sign (negative feedback is in C and D)",
        "states": n,
        "dt": float(d.dt),
        "inputs": ins,
        "outputs": outs,
        "steady_input": u0,
        "A": A.ravel().tolist() if n else [],
        "B": B.ravel().tolist() if n else [],
        "C": C.ravel().tolist() if n else [],
        "D": D.ravel().tolist(),
    }
    if not sys.isdtime(strict=True):  # the continuous design too, for the loop analysis
        design["continuous"] = {k: np.asarray(getattr(sys, k), float).tolist() for k in "ABCD"}
    if native:
        from .native_controller import write_native_controller

        return write_native_controller(design, path, ident, fmi)
    data = json.dumps(design, indent=1).encode()
    sources = code_sources() + [(data, "design.json")]
    bundle = f"ambx{'' if fmi == 2 else fmi}_{sources_digest(sources)}_{ident.lower()}"
    return build_fmu(ident, "lti_controller", "LtiControllerSlave", sources, bundle, path, fmi)


def state_feedback(K, Ki=None):
    """A state feedback as a python-control ``StateSpace`` for :func:`export_controller`:
    ``u = -K x`` (inputs x), or with integral action ``u = -K x - Ki v``, ``v' = r - y`` (inputs
    [x, y, r]: the plant's measured states, its outputs and their references)."""
    import control

    K = np.atleast_2d(np.asarray(K, float))
    if Ki is None:
        return control.ss(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((K.shape[0], 0)), -K)
    return control.ss(*integral_state_feedback(-K, -np.atleast_2d(np.asarray(Ki, float))))


EXPORT_KEYS = {"Ts", "method", "inputs", "outputs", "input_unit", "output_unit", "steady_input", "description"}


def _toml(file: Path) -> dict:
    """The TOML document ``file``; ValueError (one line) for one that is not UTF-8 TOML."""
    try:
        with open(file, "rb") as f:
            return tomllib.load(f)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{file}: malformed TOML ({e})") from None


def export_settings(file: Path | str) -> dict:
    """The ``[export]`` table of a ``.toml`` design file (keyword arguments of
    :func:`export_controller`: Ts, method, inputs, outputs, input_unit, output_unit,
    steady_input, description); empty for other files or when absent."""
    file = Path(file)
    if file.suffix.lower() != ".toml":
        return {}
    doc = _toml(file).get("export", {})
    unknown = set(doc) - EXPORT_KEYS
    if unknown:
        raise ValueError(
            f"{file}: [export] has unknown key(s) {', '.join(sorted(unknown))} "
            f"(known: {', '.join(sorted(EXPORT_KEYS))})"
        )
    return doc


def export_design_file(
    file: Path | str, path: Path | str, fmi: int = 2, name: str | None = None, native: bool = False, **overrides
) -> Path:
    """:func:`export_controller` of the design in ``file`` with its ``[export]`` settings
    (``overrides``, e.g. ``Ts=...``, win over them)."""
    kw = {**export_settings(file), **{k: v for k, v in overrides.items() if v is not None}}
    return export_controller(read_design(file), path, fmi=fmi, name=name, native=native, **kw)


def read_design(file: Path | str):
    """A python-control object from a design file: ``.npz`` (A, B, C, D and dt if discrete),
    ``.toml`` (an ``[ss]`` table A, B, C, D, dt, a ``[tf]`` table num, den, dt -- num/den per
    output-input pair as nested lists, or flat lists for SISO -- or a ``[state_feedback]`` table
    K and optionally Ki, see :func:`state_feedback`; an optional ``[export]`` table holds the
    export settings, see :func:`export_settings`), or ``.py`` (a ``design()``
    function returning the object)."""
    import control

    file = Path(file)
    if not file.is_file():
        raise ValueError(f"design file not found: {file}")
    suffix = file.suffix.lower()
    if suffix == ".npz":
        try:
            z = np.load(file)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
            raise ValueError(f"{file}: not an .npz archive of arrays ({type(e).__name__})") from None
        with z:
            missing = {"A", "B", "C", "D"} - set(z.files)
            if missing:
                raise ValueError(
                    f"{file}: missing {', '.join(sorted(missing))} (an .npz needs A, B, C, D, and dt if discrete)"
                )
            return control.ss(z["A"], z["B"], z["C"], z["D"], float(z["dt"]) if "dt" in z.files else 0)
    if suffix == ".toml":
        doc = _toml(file)
        if "ss" in doc:
            t = doc["ss"]
            try:
                return control.ss(*(np.atleast_2d(np.asarray(t[k], float)) for k in "ABCD"), t.get("dt", 0))
            except KeyError as e:
                raise ValueError(f"{file}: [ss] needs A, B, C, D (and dt if discrete); missing {e}") from None
        if "state_feedback" in doc:
            t = doc["state_feedback"]
            if "K" not in t:
                raise ValueError(f"{file}: [state_feedback] needs K (and Ki for integral action)")
            return state_feedback(t["K"], t.get("Ki"))
        if "tf" in doc:
            t = doc["tf"]
            if "num" not in t or "den" not in t:
                raise ValueError(f"{file}: [tf] needs num and den (and dt if discrete)")
            return control.tf(t["num"], t["den"], t.get("dt", 0))
        raise ValueError(f"{file}: needs an [ss], a [tf] or a [state_feedback] table")
    if suffix == ".py":
        spec = importlib.util.spec_from_file_location(f"amb_cosim_design_{file.stem}", file)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        if not callable(getattr(module, "design", None)):
            raise ValueError(f"{file}: defines no function design()")
        return module.design()
    raise ValueError(f"{file}: a design is an .npz, a .toml or a .py file")
