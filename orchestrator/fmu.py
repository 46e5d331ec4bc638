"""One FMI 2.0 co-simulation FMU instance with fast batched access (fmpy underneath).

fmpy reads the modelDescription and loads the binary; the stepping loop then calls the
fmi2 functions directly with ctypes arrays that are allocated once, so a batched get or set
costs one foreign call and no Python-side list conversion.
"""
from __future__ import annotations

import ctypes
import difflib
import shutil
from dataclasses import dataclass
from pathlib import Path

from collections import deque

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference, free)

from .errors import UserError


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str          # Real, Integer, Boolean, String, Enumeration
    causality: str     # input, output, parameter, local, ...
    variability: str
    unit: str
    start: object
    description: str


class RealBatch:
    """A fixed list of Real value references with a reusable value buffer."""

    def __init__(self, fmu: "FmuInstance", names: list[str]):
        self.names = list(names)
        self.n = len(names)
        self.vrs = (fmi2ValueReference * self.n)(*[fmu.var(n).vr for n in names])
        self.values = (fmi2Real * self.n)()
        self._get = fmu.slave._functions["fmi2GetReal"]
        self._set = fmu.slave._functions["fmi2SetReal"]
        self._c = fmu.slave.component
        self._fmu = fmu

    def get(self):
        """Read the FMU's values into ``self.values`` (and return the buffer)."""
        if self.n and self._get(self._c, self.vrs, self.n, self.values) > 1:
            raise RuntimeError(f"component {self._fmu.name!r}: fmi2GetReal failed{self._fmu.last_message()}")
        return self.values

    def set(self) -> None:
        """Write ``self.values`` into the FMU."""
        if self.n and self._set(self._c, self.vrs, self.n, self.values) > 1:
            raise RuntimeError(f"component {self._fmu.name!r}: fmi2SetReal failed{self._fmu.last_message()}")


class FmuInstance:
    """A loaded and instantiated co-simulation FMU named ``name`` in the system."""

    def __init__(self, name: str, path: Path):
        self.name = name
        self.path = Path(path)
        if not self.path.is_file():
            raise UserError(f"component {name!r}: FMU not found: {self.path}")
        try:
            self.md = read_model_description(str(self.path), validate=False)
        except Exception as e:  # fmpy raises various types for broken archives
            raise UserError(f"component {name!r}: cannot read {self.path}: {e}") from None
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise UserError(f"component {name!r}: {self.path.name} is not an FMI 2.0 co-simulation FMU "
                            f"(fmiVersion {self.md.fmiVersion})")
        self.variables: dict[str, Variable] = {}
        for v in self.md.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
            self.variables[v.name] = Variable(v.name, v.valueReference, v.type, v.causality, v.variability,
                                              unit, v.start, v.description or "")
        self.model_name = self.md.modelName
        self.feedthrough = self._read_dependencies()
        self._unzipdir = extract(str(self.path))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzipdir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.messages: deque[str] = deque(maxlen=20)     # the FMU's warnings and errors
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:
            raise UserError(f"component {name!r}: {self.path.name} failed to instantiate{self.last_message()}") from None
        self._do_step = self.slave._functions["fmi2DoStep"]

    def _log(self, env, instance, status, category, message) -> None:
        if status >= 1:                       # warning and worse
            text = message.decode(errors="replace") if message else ""
            self.messages.append(" ".join(text.split()))

    def last_message(self) -> str:
        """': <the FMU's last warning or error>' or '' (for error messages)."""
        return f": {self.messages[-1]}" if self.messages else ""

    def _read_dependencies(self) -> dict[str, set[str] | None]:
        """output name -> names of inputs it depends on directly (None = undeclared: all)."""
        out: dict[str, set[str] | None] = {}
        allv = self.md.modelVariables
        for u in self.md.outputs:
            name = u.variable.name
            if u.dependencies is None:
                out[name] = None
            else:
                out[name] = {d.name for d in u.dependencies if d.causality == "input"}
        for v in allv:
            if v.causality == "output" and v.name not in out:
                out[v.name] = None
        return out

    # ---- names ----------------------------------------------------------------------
    def var(self, name: str) -> Variable:
        v = self.variables.get(name)
        if v is None:
            close = difflib.get_close_matches(name, self.variables, n=3, cutoff=0.5)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            listing = ", ".join(sorted(n for n, x in self.variables.items() if x.causality in ("input", "output", "parameter")))
            raise UserError(f"component {self.name!r} ({self.path.name}) has no variable {name!r}{hint} "
                            f"Its variables: {listing}")
        return v

    def names(self, causality: str) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == causality]

    # ---- scalar access (initialization, events) --------------------------------------
    def set_value(self, name: str, value) -> None:
        v = self.var(name)
        if v.type == "Real":
            self.slave.setReal([v.vr], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            self.slave.setInteger([v.vr], [int(value)])
        elif v.type == "Boolean":
            self.slave.setBoolean([v.vr], [bool(value)])
        elif v.type == "String":
            self.slave.setString([v.vr], [str(value)])
        else:
            raise UserError(f"{self.name}.{name}: cannot set a variable of type {v.type}")

    def get_value(self, name: str):
        v = self.var(name)
        if v.type == "Real":
            return self.slave.getReal([v.vr])[0]
        if v.type in ("Integer", "Enumeration"):
            return self.slave.getInteger([v.vr])[0]
        if v.type == "Boolean":
            return bool(self.slave.getBoolean([v.vr])[0])
        if v.type == "String":
            s = self.slave.getString([v.vr])[0]
            return s.decode() if isinstance(s, bytes) else s
        raise UserError(f"{self.name}.{name}: cannot read a variable of type {v.type}")

    # ---- lifecycle --------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)

    def enter_init(self) -> None:
        self.slave.enterInitializationMode()

    def exit_init(self) -> None:
        self.slave.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        status = self._do_step(self.slave.component, ctypes.c_double(t), ctypes.c_double(h), 1)
        if status > 1:
            raise RuntimeError(f"component {self.name!r}: fmi2DoStep failed at t = {t:.9g} s{self.last_message()}")

    def close(self) -> None:
        try:
            self.slave.terminate()
        except Exception:
            pass
        try:
            self.slave.freeInstance()
        finally:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
