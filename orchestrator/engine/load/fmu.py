"""One FMI 2.0 or FMI 3.0 co-simulation FMU instance with fast batched access (fmpy underneath).

fmpy reads the modelDescription and loads the binary; the stepping loop then calls the FMI
get/set functions directly with ctypes arrays that are allocated once, so a batched get or
set costs one foreign call per value type and no Python-side list conversion.

Value kinds: ``real`` (FMI 2 Real, FMI 3 Float64/Float32), ``integer`` (Integer, Enumeration,
Int8..UInt64), ``boolean`` and ``string``. Binary and Clock variables are not supported.
"""

from __future__ import annotations

import ctypes
import difflib
import re
import shutil
import tempfile
import zipfile
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import ModelDescription

from ..errors import Terminated, UserError
from ..work_limits import FMU_VARIABLES
from .archives import check_archive
from .scratch import scratch

KIND = {
    "Real": "real",
    "Float64": "real",
    "Float32": "real",
    "Integer": "integer",
    "Enumeration": "integer",
    "Int8": "integer",
    "UInt8": "integer",
    "Int16": "integer",
    "UInt16": "integer",
    "Int32": "integer",
    "UInt32": "integer",
    "Int64": "integer",
    "UInt64": "integer",
    "Boolean": "boolean",
    "String": "string",
}

# FMI type -> (function suffix, ctypes element type) per FMI version
_FMI2_ACCESS = {
    "Real": ("Real", ctypes.c_double),
    "Integer": ("Integer", ctypes.c_int),
    "Enumeration": ("Integer", ctypes.c_int),
    "Boolean": ("Boolean", ctypes.c_int),
    "String": ("String", ctypes.c_char_p),
}
_FMI3_ACCESS = {
    "Float64": ("Float64", ctypes.c_double),
    "Float32": ("Float32", ctypes.c_float),
    "Int8": ("Int8", ctypes.c_int8),
    "UInt8": ("UInt8", ctypes.c_uint8),
    "Int16": ("Int16", ctypes.c_int16),
    "UInt16": ("UInt16", ctypes.c_uint16),
    "Int32": ("Int32", ctypes.c_int32),
    "UInt32": ("UInt32", ctypes.c_uint32),
    "Int64": ("Int64", ctypes.c_int64),
    "UInt64": ("UInt64", ctypes.c_uint64),
    "Enumeration": ("Int64", ctypes.c_int64),
    "Boolean": ("Boolean", ctypes.c_bool),
    "String": ("String", ctypes.c_char_p),
}


def accepts(kind: str, value) -> bool:
    """Whether a TOML/SSV ``value`` may be set on a variable of value ``kind`` (no lossy casts:
    an integer is a real, true/false is only a Boolean, text only a String)."""
    if kind == "real":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "boolean":
        return isinstance(value, bool)
    return isinstance(value, str)


@dataclass(frozen=True)
class UnitDef:
    """A unit's SI dimension and scaling: value_SI = factor * value + offset."""

    exponents: tuple[int, ...]  # kg, m, s, A, K, mol, cd, rad
    factor: float
    offset: float


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str  # the FMI type name: Real, Float64, Int32, Boolean, String, ...
    causality: str  # input, output, parameter, local, ...
    variability: str
    unit: str
    start: object
    description: str
    unit_def: UnitDef | None = None

    @property
    def kind(self) -> str:
        """real, integer, boolean, string, or the FMI type name when unsupported."""
        return KIND.get(self.type, self.type)

    @property
    def is_double(self) -> bool:
        """An FMI 2 Real or FMI 3 Float64: carried by a :class:`RealBatch`."""
        return self.type in ("Real", "Float64")


class RealBatch:
    """A fixed list of real (FMI 2 Real / FMI 3 Float64) variables with a reusable buffer."""

    def __init__(self, fmu: FmuInstance, names: list[str]):
        self.names = list(names)
        self.n = len(names)
        for n in names:
            if not fmu.var(n).is_double:
                raise UserError(f"{fmu.name}.{n} is a {fmu.var(n).type}, not a Real/Float64")
        self.vrs = (ctypes.c_uint * self.n)(*[fmu.var(n).vr for n in names])
        self.values = (ctypes.c_double * self.n)()
        self._get, self._set = fmu.accessors("Real" if fmu.fmi == 2 else "Float64")
        self._c = fmu.slave.component
        self._fmu = fmu
        self._fmi3 = fmu.fmi == 3

    def get(self):
        """Read the FMU's values into ``self.values`` (and return the buffer)."""
        if self.n:
            s = (
                self._get(self._c, self.vrs, self.n, self.values, self.n)
                if self._fmi3
                else self._get(self._c, self.vrs, self.n, self.values)
            )
            if s > 1:
                raise self._fmu.failure(s, f"get of {', '.join(self.names)}")
        return self.values

    def set(self) -> None:
        """Write ``self.values`` into the FMU."""
        if self.n:
            s = (
                self._set(self._c, self.vrs, self.n, self.values, self.n)
                if self._fmi3
                else self._set(self._c, self.vrs, self.n, self.values)
            )
            if s > 1:
                raise self._fmu.failure(s, f"set of {', '.join(self.names)}")


class TypedBatch:
    """A fixed list of variables of any supported type; ``values`` is a Python list.

    Integers and Booleans are held as Python ints (Booleans 0/1), Strings as ``bytes``; one
    foreign call per FMI type and direction.
    """

    def __init__(self, fmu: FmuInstance, names: list[str]):
        self.names = list(names)
        self.n = len(names)
        self.values: list = [0] * self.n
        self._fmu = fmu
        groups: dict[str, list[int]] = {}
        for j, n in enumerate(names):
            groups.setdefault(fmu.var(n).type, []).append(j)
        self._groups = []
        self.types: list[str] = []  # the FMI type of each group
        for typ, idx in groups.items():
            get, set_ = fmu.accessors(typ)
            ctype = fmu.ctype(typ)
            vrs = (ctypes.c_uint * len(idx))(*[fmu.var(names[j]).vr for j in idx])
            buf = (ctype * len(idx))()
            conv = (lambda x: x) if typ == "String" else (float if KIND[typ] == "real" else int)
            self._groups.append((idx, vrs, buf, get, set_, conv, typ == "String"))
            self.types.append(typ)
        self._c = fmu.slave.component
        self._fmi3 = fmu.fmi == 3

    def groups(self) -> list[tuple]:
        """(FMI type, indices into ``values``, value references, typed buffer, get, set, how a
        number becomes a value: int or float) of each type's variables, for a caller that makes
        the FMI calls itself (the compiled loop)."""
        return [(typ, *g[:6]) for typ, g in zip(self.types, self._groups)]

    def get(self) -> list:
        for idx, vrs, buf, get, _, conv, is_str in self._groups:
            m = len(idx)
            s = get(self._c, vrs, m, buf, m) if self._fmi3 else get(self._c, vrs, m, buf)
            if s > 1:
                raise self._fmu.failure(s, "get")
            for k, j in enumerate(idx):
                self.values[j] = bytes(buf[k] or b"") if is_str else conv(buf[k])
        return self.values

    def set(self) -> None:
        for idx, vrs, buf, _, set_, conv, is_str in self._groups:
            m = len(idx)
            for k, j in enumerate(idx):
                buf[k] = self.values[j] if is_str else conv(self.values[j])
            s = set_(self._c, vrs, m, buf, m) if self._fmi3 else set_(self._c, vrs, m, buf)
            if s > 1:
                raise self._fmu.failure(s, "set")


def _unit_defs(md) -> dict[str, UnitDef]:
    out = {}
    for u in md.unitDefinitions or []:
        b = u.baseUnit
        if u.name and b is not None:
            out[u.name] = UnitDef((b.kg, b.m, b.s, b.A, b.K, b.mol, b.cd, b.rad), float(b.factor), float(b.offset))
    return out


_VR = b"valueReference="


def _count_variables(name: str, path: Path) -> int:
    """The variables the modelDescription of ``path`` declares (its ``valueReference`` attributes),
    counted in the raw XML before anything is parsed."""
    try:
        with zipfile.ZipFile(path) as z, z.open("modelDescription.xml") as f:
            count, carry = 0, b""
            for block in iter(lambda: f.read(1 << 20), b""):
                buf = carry + block
                count += buf.count(_VR)
                carry = buf[1 - len(_VR) :]  # shorter than the needle: one split between blocks is found next
            return count
    except KeyError:
        raise UserError(f"component {name!r}: {path.name} has no modelDescription.xml") from None
    except (zipfile.BadZipFile, OSError, EOFError) as e:
        raise UserError(f"component {name!r}: cannot read {path}: {e}") from None


def _read_description(name: str, path: Path, max_variables: int = FMU_VARIABLES):
    """The checked modelDescription of the FMU ``path`` of component ``name`` (FMI 2.0 or 3.0,
    co-simulation), after the archive itself and the number of its variables are checked."""
    check_archive(path, f"component {name!r}")
    n = _count_variables(name, path)
    if n > max_variables:
        raise UserError(
            f"component {name!r}: {path.name} declares {n:,} variables, more than {max_variables:,} "
            "(the run file's max_fmu_variables allows more)"
        )
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as e:  # fmpy raises various types for broken archives
        raise UserError(f"component {name!r}: cannot read {path}: {e}") from None
    if md.fmiVersion not in ("2.0", "3.0") or md.coSimulation is None:
        raise UserError(
            f"component {name!r}: {path.name} is not an FMI 2.0 or 3.0 co-simulation FMU "
            f"(fmiVersion {md.fmiVersion}, co-simulation: {md.coSimulation is not None})"
        )
    ident = md.coSimulation.modelIdentifier
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", ident or ""):  # it names the binary to load
        raise UserError(
            f"component {name!r}: {path.name} has modelIdentifier {ident!r}, which is not a C identifier "
            "(FMI 2.0/3.0: it names the FMU's functions and its binary file)"
        )
    return md


#: FMUs unpacked once in this process and kept until it exits (``FmuInstance(reuse=True)``):
#: (the FMU file: path, inode, size, modification time [ns]; variable limit) -> (unpacked
#: folder, its checked description)
_UNPACKED: dict[tuple, tuple[str, ModelDescription]] = {}


class FmuInstance:
    """A loaded and instantiated co-simulation FMU (FMI 2.0 or 3.0) named ``name`` in the system."""

    def __init__(self, name: str, path: Path, max_variables: int = FMU_VARIABLES, reuse: bool = False):
        """``max_variables``: an FMU that declares more is refused before its description is parsed.
        ``reuse``: the FMU is unpacked and its description read once per process (keyed by the
        file: a file rewritten or replaced is another FMU) and the folder kept for the next instance of it, which FMI allows (a
        sweep point instantiates the same FMUs again); else each instance unpacks its own copy
        and removes it when closed."""
        self.name = name
        self.path = Path(path)
        if not self.path.is_file():
            raise UserError(f"component {name!r}: FMU not found: {self.path}")
        key = None
        if reuse:
            st = self.path.stat()
            key = (str(self.path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns, max_variables)
        kept = _UNPACKED.get(key) if key else None
        self.md = kept[1] if kept else _read_description(name, self.path, max_variables)
        self.fmi = 2 if self.md.fmiVersion == "2.0" else 3
        units = _unit_defs(self.md)
        self.variables: dict[str, Variable] = {}
        for v in self.md.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None) or ""
            self.variables[v.name] = Variable(
                v.name,
                v.valueReference,
                v.type,
                v.causality,
                v.variability,
                unit,
                v.start,
                v.description or "",
                units.get(unit),
            )
        self.model_name = self.md.modelName
        self.feedthrough = self._read_dependencies()
        self.messages: deque[str] = deque(maxlen=20)  # the FMU's warnings and errors (all lines: log_all)
        self.errors_logged = 0  # messages of status Error or Fatal so far
        #: log lines of every status are kept and passed on, not only warnings and worse
        #: (:meth:`debug_logging` sets it)
        self.log_all = False
        #: where the log lines go: ``on_log(status, category, message)``; until one is set they
        #: wait in ``log_lines`` (those of instantiation)
        self.on_log: Callable[[int, str, str], None] | None = None
        self.log_lines: list[tuple[int, str, str]] = []
        self._owns_folder = not reuse  # removed by close
        self._key = key
        if kept:
            self._unzipdir = kept[0]
        else:
            unzipdir = tempfile.mkdtemp(prefix="fmu-", dir=scratch())
            try:
                self._unzipdir = extract(str(self.path), unzipdir=unzipdir)
            except (zipfile.BadZipFile, OSError, EOFError, ValueError) as e:  # e.g. a member larger than declared
                shutil.rmtree(unzipdir, ignore_errors=True)
                raise UserError(f"component {name!r}: cannot unpack {self.path}: {e}") from None
            if key:
                _UNPACKED[key] = (self._unzipdir, self.md)
        try:
            self._instantiate()
        except Exception as e:
            if self._owns_folder:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise UserError(
                f"component {name!r}: {self.path.name} failed to load or instantiate "
                f"({type(e).__name__}: {e}){self.last_message()}"
            ) from None
        f = self.slave._functions
        if self.fmi == 2:
            self._do_step = f["fmi2DoStep"]
        else:
            self._do_step = f["fmi3DoStep"]
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last_t = ctypes.c_double()
            self._step_args = [ctypes.byref(x) for x in self._flags] + [ctypes.byref(self._last_t)]
        self._start_stop: tuple[float, float | None] = (0.0, None)
        #: "ok", or "error"/"fatal" once a call returned that status (FMI 2.0/3.0 state machines:
        #: after Error only FreeInstance may follow, after Fatal nothing)
        self.state = "ok"

    @property
    def folder(self) -> Path:
        """Where the FMU is unpacked."""
        return Path(self._unzipdir)

    def _instantiate(self) -> None:
        """Load the FMU's binary and instantiate it with logging on (the log callbacks are ours)."""
        ident = self.md.coSimulation.modelIdentifier
        if self.fmi == 2:
            self.slave = FMU2Slave(
                guid=self.md.guid, unzipDirectory=self._unzipdir, modelIdentifier=ident, instanceName=self.name
            )
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        else:
            self.slave = FMU3Slave(
                guid=self.md.guid, unzipDirectory=self._unzipdir, modelIdentifier=ident, instanceName=self.name
            )
            self.slave.instantiate(loggingOn=True, logMessage=self._log3)

    def failure(self, status: int, what: str, when: str = "") -> RuntimeError:
        """Record a failed call's status (2 Discard, 3 Error, 4 Fatal) and return the one-line
        error to raise: ``component 'x': <what> failed<when>: <the FMU's last log lines>``."""
        if status >= 4:
            self.state = "fatal"
        elif status == 3 and self.state == "ok":
            self.state = "error"
        return RuntimeError(f"component {self.name!r}: {what} failed{when}{self.last_message()}")

    def _call(self, what: str, fn, *args, **kw):
        """A lifecycle call through fmpy; a failure marks the state and is one RuntimeError line."""
        try:
            return fn(*args, **kw)
        except Exception as e:
            raise self.failure(getattr(e, "status", 4), what) from None

    def _log2(self, env, instance, status, category, message) -> None:
        """The FMU's logger callback: status 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending."""
        if status >= 3:  # error, fatal: a Discard after one is a failure, not an end
            self.errors_logged += 1
        if not (self.log_all or 1 <= status <= 4):
            return
        text = " ".join((message.decode(errors="replace") if message else "").split())
        self.messages.append(text)
        line = (status, category.decode(errors="replace") if category else "", text)
        if self.on_log is None:
            self.log_lines.append(line)
        else:
            self.on_log(*line)

    def debug_logging(self) -> None:
        """Switch the FMU's debug logging on for all its log categories (FMI: no categories named)
        and keep its log lines of every status."""
        self.log_all = True
        self._call("setDebugLogging", self.slave.setDebugLogging, True, [])

    def _log3(self, env, status, category, message) -> None:
        self._log2(env, None, status, category, message)

    def last_message(self) -> str:
        """': <the FMU's last two warnings or errors>' (its last two lines of any status with
        :attr:`log_all`) or '' (for error messages): a failing call often logs its reason first
        and a generic status line after it."""
        return f": {' | '.join(list(self.messages)[-2:])}" if self.messages else ""

    def _read_dependencies(self) -> dict[str, set[str] | None]:
        """output name -> names of inputs it depends on directly (None = undeclared: all)."""
        out: dict[str, set[str] | None] = {}
        for u in self.md.outputs:
            name = u.variable.name
            if u.dependencies is None:
                out[name] = None
            else:
                out[name] = {d.name for d in u.dependencies if d.causality == "input"}
        for v in self.md.modelVariables:
            if v.causality == "output" and v.name not in out:
                out[v.name] = None
        return out

    # ---- names and types --------------------------------------------------------------
    def var(self, name: str) -> Variable:
        v = self.variables.get(name)
        if v is None:
            close = difflib.get_close_matches(name, self.variables, n=3, cutoff=0.5)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            listing = ", ".join(
                sorted(n for n, x in self.variables.items() if x.causality in ("input", "output", "parameter"))
            )
            raise UserError(
                f"component {self.name!r} ({self.path.name}) has no variable {name!r}{hint} Its variables: {listing}"
            )
        return v

    def names(self, causality: str) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == causality]

    def _access(self, typ: str) -> tuple[str, object]:
        table = _FMI2_ACCESS if self.fmi == 2 else _FMI3_ACCESS
        if typ not in table:
            raise UserError(
                f"component {self.name!r}: variables of type {typ} are not supported (supported: {', '.join(table)})"
            )
        return table[typ]

    def accessors(self, typ: str):
        """(get, set) raw FMI functions for variables of FMI type ``typ``."""
        suffix, _ = self._access(typ)
        f = self.slave._functions
        p = "fmi2" if self.fmi == 2 else "fmi3"
        return f[f"{p}Get{suffix}"], f[f"{p}Set{suffix}"]

    def function(self, name: str):
        """The raw FMI function ``name`` (e.g. ``fmi2DoStep``) of the loaded binary, for a caller
        that calls it itself (the compiled loop)."""
        return self.slave._functions[name]

    def ctype(self, typ: str):
        return self._access(typ)[1]

    def batch(self, names: list[str]):
        """A :class:`RealBatch` when every name is a double, else a :class:`TypedBatch`."""
        if all(self.var(n).is_double for n in names):
            return RealBatch(self, names)
        return TypedBatch(self, names)

    # ---- scalar access (initialization, events) --------------------------------------
    def set_value(self, name: str, value) -> None:
        v = self.var(name)
        b = TypedBatch(self, [name])
        if v.kind == "string":
            b.values[0] = str(value).encode()
        elif v.kind == "real":
            b.values[0] = float(value)
        elif v.kind in ("integer", "boolean"):
            b.values[0] = int(value)
        b.set()

    def get_value(self, name: str):
        v = self.var(name)
        x = TypedBatch(self, [name]).get()[0]
        if v.kind == "boolean":
            return bool(x)
        if v.kind == "string":
            return x.decode(errors="replace")
        return x

    # ---- lifecycle --------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float) -> None:
        self._start_stop = (start_time, stop_time)
        if self.fmi == 2:
            self._call("setupExperiment", self.slave.setupExperiment, startTime=start_time, stopTime=stop_time)

    def enter_init(self) -> None:
        if self.fmi == 2:
            self._call("enterInitializationMode", self.slave.enterInitializationMode)
        else:
            t0, t1 = self._start_stop
            self._call("enterInitializationMode", self.slave.enterInitializationMode, startTime=t0, stopTime=t1)

    def exit_init(self) -> None:
        self._call("exitInitializationMode", self.slave.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        """One doStep from ``t`` over ``h``; raises :class:`Terminated` where the FMU asks to end the
        simulation, a one-line RuntimeError where the step failed."""
        if self.fmi == 2:
            status = self._do_step(self.slave.component, ctypes.c_double(t), ctypes.c_double(h), 1)
        else:
            status = self._do_step(self.slave.component, ctypes.c_double(t), ctypes.c_double(h), True, *self._step_args)
            if status <= 2 and (self._flags[1].value or self._flags[2].value):  # terminateSimulation, earlyReturn
                raise self.ended_by_step()
        if status > 1:
            self.step_failed(status, t, h)

    def step_flags(self) -> list:
        """FMI 3.0: the variables its doStep writes (eventHandlingNeeded, terminateSimulation,
        earlyReturn, lastSuccessfulTime), for a caller that calls doStep itself (the compiled loop)."""
        return [*self._flags, self._last_t]

    def ended_by_step(self) -> Terminated:
        """FMI 3.0: the end of the run its last doStep asked for (terminateSimulation or
        earlyReturn set), at its last successful time."""
        what = "asked to terminate" if self._flags[1].value else "returned early"
        return Terminated(self.name, self._last_t.value, f" (it {what}){self.last_message()}")

    def step_failed(self, status: int, t: float, h: float) -> NoReturn:
        """Raise for a doStep from ``t`` over ``h`` that returned ``status`` > OK (FMI 2.0):
        :class:`Terminated` for Discard with the Terminated status (at the last successful time,
        else t + h) where the FMU logged no error (pythonfmu FMUs report Terminated with every
        refused step: their error message tells a refusal from an end), else the failure, Discard
        named as such."""
        if self.fmi == 2 and status == 2:
            try:
                ended = self.slave.getBooleanStatus(3) and not self.errors_logged  # fmi2Terminated
            except Exception:
                ended = False
            if ended:
                try:
                    reached = self.slave.getRealStatus(2)  # fmi2LastSuccessfulTime
                except Exception:
                    reached = t + h
                raise Terminated(self.name, reached, self.last_message())
            raise self.failure(status, "fmi2DoStep", f" at t = {t:.9g} s (Discard: the step could not be completed)")
        raise self.failure(status, f"fmi{self.fmi}DoStep", f" at t = {t:.9g} s")

    def close(self) -> None:
        """Terminate and free the instance as its state allows, and remove its extracted folder
        (unless it is kept for reuse; after an Error or Fatal the next instance of the FMU
        unpacks a fresh copy).

        After Fatal no call at all goes into the instance (its binary stays loaded until the
        process ends); after Error only FreeInstance.
        """
        try:
            if self.state == "ok":
                try:
                    self.slave.terminate()
                except Exception:
                    pass
            if self.state != "fatal":
                self.slave.freeInstance()
        finally:
            if self._owns_folder:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
            elif self.state != "ok" and self._key:  # the next instance unpacks a fresh copy
                _UNPACKED.pop(self._key, None)
