"""Common machinery of our slaves: SI units on every Real, fast vectorized get/set.

Written once for FMI 2.0 and 3.0 (:mod:`.fmi` picks pythonfmu or pythonfmu3 per bundle).

A slave declares its variables with :meth:`AmbSlave.real`; values live in one list indexed
by value reference, so ``fmi2GetReal``/``fmi2SetReal`` cost one list access per value. Outputs
are refreshed lazily by :meth:`AmbSlave.refresh_outputs` when an input changed (direct
feedthrough, declared per output in ``DEPENDS``) or after a step.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

from .fmi import FMI, Causality, Real, SlaveBase, Status, Variability

BUNDLE = Path(__file__).resolve().parents[1]
PACKAGE = __package__.split(".")[0]

# The pythonfmu 0.7 native loader drops one reference to the entry module's dict each time
# it instantiates the FMU (it looks the class up with borrowed references). Each instance
# gives one back here, so loading an FMU any number of times never frees a live module.
_ENTRY_DICT_PINS: list = []


def bundle_root(resources: str | None = None) -> Path:
    """This FMU's bundle folder, ``<resources>/<bundle>``.

    ``resources`` is the FMU instance's resources folder. It is preferred over this module's
    own location: a host may have imported this module from an FMU it has since unloaded and
    deleted, and reuse it (same name, same code) for a later FMU.
    """
    return Path(resources) / PACKAGE if resources and (Path(resources) / PACKAGE).is_dir() else BUNDLE


def bundled_model(name: str, resources: str | None = None) -> dict:
    """Data of the machine packed into the FMU: ``<resources>/<bundle>/machine/<name>.toml``
    (``name``: a data role such as ``rotor``, or ``machine`` for machine.toml)."""
    f = bundle_root(resources) / "machine" / f"{name}.toml"
    if not f.is_file():
        raise ValueError(f"this FMU carries no {name} data (machine/{name}.toml)")
    with open(f, "rb") as fh:
        return tomllib.load(fh)


class AmbSlave(SlaveBase):
    """Base slave. Subclasses set UNITS via :meth:`real` and implement the hooks."""

    author = "amb-cosim"
    license = "MIT"

    #: output name -> names of inputs it depends on directly (feedthrough); absent = none
    DEPENDS: dict[str, tuple[str, ...]] = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if FMI == 3:  # pythonfmu3's base sets these on the instance (to None)
            cls = type(self)
            self.description, self.author, self.license = cls.description, cls.author, cls.license
        entry = sys.modules.get(type(self).__module__)
        if entry is not None:
            _ENTRY_DICT_PINS.append(entry.__dict__)
        self.si_units: dict[str, str] = {}
        self.values: list = []
        self._dirty = True
        self._ready = False
        self._time_vr = None  # FMI 3 requires the independent variable: time [s]
        if FMI == 3:
            self._time_vr = len(self.vars)
            self.values.append(0.0)
            self.register_variable(
                Real(
                    "time",
                    causality=Causality.independent,
                    variability=Variability.continuous,
                    description="simulation time",
                    getter=lambda: self.values[self._time_vr],
                )
            )
            self.si_units["time"] = "s"

    # ---- declaration ----------------------------------------------------------------
    def real(
        self,
        name: str,
        causality: str,
        unit: str,
        start: float = 0.0,
        description: str = "",
        tunable: bool = False,
        flag: bool = False,
    ) -> int:
        """Register a Real with SI ``unit`` ('' = dimensionless); returns its value reference.
        ``flag``: an output that is 0 or 1 and changes only at communication points (discrete)."""
        vr = len(self.vars)
        while len(self.values) <= vr:
            self.values.append(0.0)
        self.values[vr] = float(start)
        caus = {"input": Causality.input, "output": Causality.output, "parameter": Causality.parameter}[causality]
        kw = {}
        if causality == "parameter":
            kw["variability"] = Variability.tunable if tunable else Variability.fixed
        elif flag:
            kw["variability"] = Variability.discrete
        values = self.values

        def getter(vr=vr):
            if self._dirty and self._ready:
                self.refresh_outputs()
            return values[vr]

        def setter(v, vr=vr):
            values[vr] = v
            self._on_set(vr)

        self.register_variable(
            Real(name, causality=caus, description=description or None, getter=getter, setter=setter, **kw)
        )
        self.si_units[name] = unit
        return vr

    def reals(self, prefix: str, causality: str, unit: str, what: str, names, flag: bool = False) -> list[int]:
        """One Real ``<prefix>_<name>`` per name (e.g. per axis), described as ``<what> <name>``
        (``flag``: see :meth:`real`)."""
        return [self.real(f"{prefix}_{n}", causality, unit, 0.0, f"{what} {n}", flag=flag) for n in names]

    @staticmethod
    def block(*groups: list[int]) -> slice:
        """The slice of ``values`` covering value references registered one after another."""
        vrs = [vr for g in groups for vr in g]
        if vrs != list(range(vrs[0], vrs[0] + len(vrs))):
            raise RuntimeError("variables of a block must be registered consecutively")
        return slice(vrs[0], vrs[-1] + 1)

    # ---- stepping -------------------------------------------------------------------
    def setup_experiment(self, start_time=0.0, *args):
        if self._time_vr is not None:
            self.values[self._time_vr] = start_time or 0.0

    def do_step(self, current_time, step_size):
        ok = self.step(current_time, step_size)
        if ok and self._time_vr is not None:
            self.values[self._time_vr] = current_time + step_size
        return ok

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance the component from ``current_time`` by ``step_size`` [s]; False on error."""
        raise NotImplementedError

    # ---- hooks ----------------------------------------------------------------------
    def _on_set(self, vr: int) -> None:
        if self.DEPENDS:
            self._dirty = True

    def refresh_outputs(self) -> None:
        """Write the outputs for the present state and inputs into ``self.values``."""
        self._dirty = False

    def build(self) -> None:
        """Create the component from the parameter values (called once at initialization)."""

    def exit_initialization_mode(self):
        """Build the component; a bad parameter value is refused with its reason in the FMI log.

        (pythonfmu 0.7 ignores a False return here, so the error is logged and raised: the
        host sees the call fail, with the reason in the log and in pythonfmu's message.)"""
        try:
            self.build()
        except ValueError as e:
            self.log(f"{self.instance_name}: {e}", Status.error)
            raise
        self._ready = True
        self.refresh_outputs()
        return True

    # ---- fast FMI access -------------------------------------------------------------
    def get_real(self, vrs):
        if self._dirty and self._ready:
            self.refresh_outputs()
        v = self.values
        return [v[i] for i in vrs]

    def set_real(self, vrs, values):
        v = self.values
        for i, x in zip(vrs, values):
            v[i] = x
        if self.DEPENDS:  # outputs depend directly on inputs (feedthrough)
            self._dirty = True
        self._after_set(vrs)

    get_float64 = get_real  # the same fast paths under their FMI 3 names
    set_float64 = set_real

    def _after_set(self, vrs) -> None:
        """Called after a batch set (e.g. to apply a tunable parameter)."""
