"""Building FMUs: ``build`` (a machine's FMUs into the cache) and ``export-controller`` (any linear design as an FMU)."""

from __future__ import annotations

from ...models import SHIPPED, machine
from ..engine.errors import UserError


def _build(a) -> int:
    from ...fmus.packaging.builder import build
    from ..amb.runtime.our_fmus import ensure

    m = machine(a.machine)
    try:
        out = (
            build(m, a.dest, fmi=a.fmi, native=a.native)
            if a.dest
            else ensure(m, fmi=a.fmi, quiet=False, native=a.native)
        )
    except ValueError as e:
        raise UserError(f"build: {e}") from None
    for ident, path in out.items():
        print(f"{ident:<15} {path}")
    return 0


def _export_controller(a) -> int:
    from ...fmus.packaging.export_controller import export_design_file

    def names(s):
        return [x.strip() for x in s.split(",")] if s else None

    def units(s):
        return None if not s else s.strip() if "," not in s else names(s)

    try:
        steady = [float(x) for x in a.steady_input.split(",")] if a.steady_input else None
        # the options given win over a .toml design's [export] table
        out = export_design_file(
            a.design,
            a.output,
            fmi=a.fmi,
            name=a.name,
            native=a.native,
            inputs=names(a.inputs),
            outputs=names(a.outputs),
            Ts=a.Ts,
            method=a.method,
            input_unit=units(a.input_unit),
            output_unit=units(a.output_unit),
            steady_input=steady,
        )
    except ValueError as e:
        raise UserError(str(e)) from None
    print(f"wrote {out}")
    return 0


def add_build(sub) -> None:
    b = sub.add_parser("build", help="build the rotor, actuator, controller and compensator FMUs of a machine")
    b.add_argument(
        "--machine",
        default=str(SHIPPED),
        help="machine folder (with machine.toml; default: the shipped Lantto machine)",
    )
    b.add_argument(
        "--fmi", type=int, choices=(2, 3), default=2, help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3)"
    )
    b.add_argument("--dest", help="output folder (default: the per-user FMU cache, $AMB_COSIM_FMU_DIR to move it)")
    b.add_argument(
        "--native",
        action="store_true",
        help="the native (C) builds, of the FMI version asked for, of the FMUs that have one (the rotor, actuator, position controller, compensator and design controllers)",
    )
    b.set_defaults(func=_build)


def add_export_controller(sub) -> None:
    ec = sub.add_parser("export-controller", help="turn a controller design (.npz, .toml, .py) into an FMU")
    ec.add_argument(
        "design",
        help=".npz (A, B, C, D[, dt]), .toml ([ss] or [tf] table) or .py (a design() function "
        "returning a python-control StateSpace or TransferFunction; the file is executed as Python: "
        "export only .py files you trust)",
    )
    ec.add_argument("-o", "--output", required=True, help="FMU file to write (its stem is the model identifier)")
    ec.add_argument("--inputs", help="comma-separated input names (default u_1,u_2,..)")
    ec.add_argument("--outputs", help="comma-separated output names (default y_1,y_2,..)")
    ec.add_argument("--input-unit", help="unit of every input, or one per input, comma-separated (e.g. m)")
    ec.add_argument("--output-unit", help="unit of every output, or one per output (e.g. A)")
    ec.add_argument("--Ts", type=float, help="sample period [s] for a continuous design")
    ec.add_argument(
        "--method",
        choices=("tustin", "zoh", "foh"),
        help="discretization (default: the design file's [export] method, else tustin)",
    )
    ec.add_argument(
        "--steady-input", help="comma-separated constant input the state starts in equilibrium for (default: at rest)"
    )
    ec.add_argument("--name", help="model identifier (default: the output file's stem)")
    ec.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    ec.add_argument(
        "--native",
        action="store_true",
        help="a C FMU (of the --fmi version, compiled with the system C compiler): no Python needed in the host",
    )
    ec.set_defaults(func=_export_controller)
