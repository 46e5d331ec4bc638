"""The compiled stepping loop: blocks of communication points run in C (``fastpath.c``).

The Python loop of :class:`~.master.Simulation` costs some 20 us per macro step in FFI calls
and bookkeeping, more than native FMUs need to compute a step. Where nothing needs Python
between two points -- no scheduled event or parameter change, no input manipulation that varies,
no algebraic loop to iterate; events may add impulses and sines -- :class:`FastPath` hands a
block of points to ``fp_run``, which
calls the FMUs' FMI 2.0 or 3.0 functions through their pointers with the same buffers, in the same
order, with the same sample-and-hold and multirate rule, and checks the limits and finite outputs
the same way. Logged points are copied into rows; after the block the observers sample each row
in order, as they would have in the loop (observers only read the buffers), or take the rows at once
(``Observer.sample_rows``: the MCAP recorder lays a block's messages out in C, :mod:`.row_layout`). A failure stops the
block at its point with the error the Python loop raises there. The recordings of both loops are
the same bit for bit (tests/test_fastpath.py).

Why a small C file compiled at first use (``cc``, cached per source hash in the user cache, a
private folder: :mod:`..load.cache`)
rather than cffi or numba: it needs nothing but the compiler the native FMUs already need,
ctypes calls it like the FMUs, and a machine without a compiler keeps the Python loop.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import Diverged, Terminated, UserError, mark_step
from ..load.cache import cached, private_folder
from ..load.fmu import TypedBatch
from .plan import StepPlan

SOURCE = Path(__file__).with_name("fastpath.c")
#: points per block at most, logged rows per call, and the wall time [s] a call may take: the
#: loop returns to Python within about that long (plus one point), where a stop request is seen
MAX_BLOCK = 4096
ROWS = 1024
BUDGET = 0.005

_lib: ctypes.CDLL | None = None
_error: str | None = None


class Term(ctypes.Structure):
    _fields_ = [
        ("kind", ctypes.c_int),
        ("c", ctypes.c_double),
        ("w", ctypes.c_double),
        ("te", ctypes.c_double),
        ("ph", ctypes.c_double),
    ]


class Op(ctypes.Structure):
    _fields_ = [
        ("j", ctypes.c_int),
        ("mode", ctypes.c_int),
        ("src", ctypes.c_void_p),
        ("a", ctypes.c_double),
        ("b", ctypes.c_double),
        ("terms", ctypes.c_void_p),
        ("nterms", ctypes.c_int),
    ]


COPY, AFFINE, CONSTANT = 0, 1, 2
TERM_KINDS = {"set": 0, "add": 1, "sine": 2, "ramp": 3}


class Typed(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_int),
        ("fn", ctypes.c_void_p),
        ("vrs", ctypes.c_void_p),
        ("n", ctypes.c_size_t),
        ("idx", ctypes.c_void_p),
        ("buf", ctypes.c_void_p),
    ]


#: the C loop's code of each FMI type it exchanges through doubles, which hold every value of these
#: exactly (FMI 2.0 Integers, Enumerations and Booleans are C ints; FMI 3.0 Booleans C bools)
TYPE_CODES = {"Float32": 0, "Int8": 1, "UInt8": 2, "Int16": 3, "UInt16": 4, "Int32": 5, "UInt32": 6}
TYPE_CODES_2 = {"Integer": 5, "Enumeration": 5, "Boolean": 5}
BOOL_3 = 7


def type_code(typ: str, fmi: int) -> int | None:
    """The C loop's code of FMI type ``typ`` (None: the Python loop carries it, e.g. 64-bit
    integers, which a double does not hold exactly, and Strings)."""
    if fmi == 2:
        return TYPE_CODES_2.get(typ)
    return BOOL_3 if typ == "Boolean" else TYPE_CODES.get(typ)


class Batch(ctypes.Structure):
    _fields_ = [
        ("vrs", ctypes.c_void_p),
        ("n", ctypes.c_size_t),
        ("values", ctypes.c_void_p),
        ("ops", ctypes.c_void_p),
        ("nops", ctypes.c_int),
        ("typed", ctypes.c_void_p),
        ("ntyped", ctypes.c_int),
    ]


class Inst(ctypes.Structure):
    _fields_ = [
        ("comp", ctypes.c_void_p),
        ("fmi", ctypes.c_int),
        ("set", ctypes.c_void_p),
        ("get", ctypes.c_void_p),
        ("step", ctypes.c_void_p),
        ("event", ctypes.c_void_p),
        ("terminate", ctypes.c_void_p),
        ("returned", ctypes.c_void_p),
        ("last", ctypes.c_void_p),
        ("out_vrs", ctypes.c_void_p),
        ("nout", ctypes.c_size_t),
        ("out", ctypes.c_void_p),
        ("tout", ctypes.c_void_p),
        ("ntout", ctypes.c_int),
        ("tvals", ctypes.c_void_p),
        ("ntvals", ctypes.c_size_t),
        ("early", ctypes.c_void_p),
        ("nearly", ctypes.c_int),
        ("late", ctypes.c_void_p),
        ("nlate", ctypes.c_int),
        ("multiple", ctypes.c_long),
    ]


class Limit(ctypes.Structure):
    _fields_ = [("x", ctypes.c_void_p), ("bound", ctypes.c_double)]


class Plan(ctypes.Structure):
    _fields_ = [
        ("inst", ctypes.c_void_p),
        ("ninst", ctypes.c_int),
        ("limits", ctypes.c_void_p),
        ("nlimits", ctypes.c_int),
        ("t0", ctypes.c_double),
        ("h", ctypes.c_double),
        ("offset", ctypes.c_double),
        ("every", ctypes.c_long),
        ("rows", ctypes.c_void_p),
        ("row_capacity", ctypes.c_long),
        ("rowlen", ctypes.c_long),
        ("budget", ctypes.c_double),
    ]


def cache_dir() -> Path:
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("amb-cosim")) / "engine"


def _compile(out: Path) -> None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise OSError("no C compiler ($CC, cc, gcc, clang)")
    r = subprocess.run(
        [cc, "-std=c99", "-O2", "-fPIC", "-shared", str(SOURCE), "-o", str(out), "-lm"],
        capture_output=True,
        text=True,
        check=False,
    )
    if r.returncode != 0:
        raise OSError(f"{cc} failed: {r.stderr.strip()[:300]}")


def library() -> ctypes.CDLL | None:
    """The compiled loop (built on first use into a private cache folder, verified by its hash
    before every load); None when it cannot be built or the cache is not private (see :func:`unavailable`)."""
    global _lib, _error
    if _lib is not None or _error is not None:
        return _lib
    src = SOURCE.read_bytes()
    ext = {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")
    try:
        folder = private_folder(cache_dir(), "compiled-loop cache")
        lib = cached(folder / f"fastpath-{hashlib.sha256(src).hexdigest()[:12]}{ext}", _compile)
        _lib = ctypes.CDLL(str(lib))
        _lib.fp_run.restype = ctypes.c_int
        _lib.fp_run.argtypes = [
            ctypes.POINTER(Plan),
            ctypes.c_long,
            ctypes.c_long,
            ctypes.POINTER(ctypes.c_long),
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(ctypes.c_long),
        ]
        _lib.fp_layout.restype = None
        _lib.fp_layout.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_int]
        _lib.fp_layout.argtypes += [ctypes.c_void_p] * 3 + [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p]
        _lib.fp_layout.argtypes += [ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p]
    except (OSError, UserError) as e:
        _error = str(e)
    return _lib


def unavailable() -> str | None:
    """Why the compiled loop could not be built (None if it was, or was not tried yet)."""
    return _error


def _address(buf, i: int) -> int:
    return ctypes.addressof(buf) + i * ctypes.sizeof(ctypes.c_double)


def _refusal(x: float) -> BaseException:
    """The error Python's int() raises for the non-finite ``x``."""
    try:
        int(x)
    except (ValueError, OverflowError) as e:
        return e
    return RuntimeError(f"{x!r} was refused as an integer by the compiled loop but not by int()")


def first_point_at(T: float, t0: float, h: float, k0: int) -> int:
    """The first point k >= k0 with t0 + k h >= T (the loop's own float comparison)."""
    if T == float("inf"):
        return sys.maxsize
    k = max(k0, int((T - t0) / h) - 1)
    while k > k0 and t0 + (k - 1) * h >= T:
        k -= 1
    while t0 + k * h < T:
        k += 1
    return k


class FastPath:
    """Blocks of points of one :class:`~.master.Simulation` run in C. Build with :meth:`of`."""

    def __init__(
        self,
        plan: StepPlan,
        limits,
        t0: float,
        h: float,
        offset: float,
        every: int,
        lib: ctypes.CDLL,
        point: ctypes.c_long | None = None,
    ):
        self.lib, self.plan, self.limits = lib, plan, limits
        self.t0, self.h, self.every = t0, h, every
        self._keep = []  # every ctypes array the C structures point into
        #: (ops array, index, source address or None, base, manipulator) of each manipulated input
        self._manipulated: list[tuple] = []
        #: (id of an ops array, index) -> the op's current Term array
        self._terms: dict[tuple[int, int], ctypes.Array] = {}
        #: id of a typed batch's values -> the doubles the C loop holds them in
        self._shadows: dict[int, ctypes.Array] = {}
        #: (values, doubles, conversions) of each instance's typed outputs
        self._typed_outs = [self._typed_outputs(p.typed_outputs) for p in plan.instances if p.typed_outputs.n]
        insts = (Inst * len(plan.instances))()
        self.rowlen = 0
        for i, p in enumerate(plan.instances):
            fmu = p.fmu
            getter, setter = fmu.accessors("Real" if fmu.fmi == 2 else "Float64")
            (early, nearly), (late, nlate) = self._batches(p.early, fmu.fmi), self._batches(p.late, fmu.fmi)
            out, tout = p.outputs, p.typed_outputs
            tgroups, ntgroups = self._typed(tout, fmu.fmi, 4) if tout.n else (None, 0)
            flags = [ctypes.addressof(f) for f in fmu.step_flags()] if fmu.fmi == 3 else [None] * 4
            insts[i] = Inst(
                fmu.slave.component,
                fmu.fmi,
                ctypes.cast(setter, ctypes.c_void_p),
                ctypes.cast(getter, ctypes.c_void_p),
                ctypes.cast(fmu.function(f"fmi{fmu.fmi}DoStep"), ctypes.c_void_p),
                *flags,
                ctypes.addressof(out.vrs),
                out.n,
                ctypes.addressof(out.values),
                tgroups,
                ntgroups,
                ctypes.addressof(self._shadows[id(tout.values)]) if tout.n else None,
                tout.n,
                early,
                nearly,
                late,
                nlate,
                p.multiple,
            )
            self.rowlen += out.n + tout.n
        checks = limits.checks if limits else []
        lims = (Limit * max(len(checks), 1))()
        for i, (buf, j, bound, _) in enumerate(checks):
            lims[i] = Limit(_address(buf, j), bound)
        self.rows = (ctypes.c_double * (ROWS * max(self.rowlen, 1)))()
        self._keep += [insts, lims, self.rows]
        self.c_plan = Plan(
            ctypes.addressof(insts),
            len(insts),
            ctypes.addressof(lims),
            len(checks),
            t0,
            h,
            offset,
            every,
            ctypes.addressof(self.rows),
            ROWS,
            self.rowlen,
            BUDGET,
        )
        #: the point being stepped, written by the C loop at every point (``point``: the caller's)
        self._k = point if point is not None else ctypes.c_long()
        self._who, self._batch = ctypes.c_int(), ctypes.c_int()
        self._status, self._nrows = ctypes.c_int(), ctypes.c_long()
        self._outs = [(p.outputs.values, p.outputs.n) for p in plan.instances]
        self._columns, col = {}, 0
        for p in plan.instances:
            self._columns[id(p.outputs.values)] = col
            self._columns[id(p.typed_outputs.values)] = col + p.outputs.n
            col += p.outputs.n + p.typed_outputs.n
        self.points = 0  # points handed to the compiled loop

    @classmethod
    def of(
        cls,
        plan: StepPlan,
        algorithm,
        limits,
        t0: float,
        h: float,
        offset: float,
        every: int,
        point: ctypes.c_long | None = None,
    ) -> tuple[FastPath | None, str]:
        """The compiled loop of a plan stepped by ``algorithm`` (``limits``, times [s], the settle
        ``offset`` [s] of the FMU time, the logging interval in points), or (None, why not);
        ``point`` receives the point being stepped (the time of an FMU's log line)."""
        from .algorithms import GaussSeidel, Jacobi

        if type(algorithm) not in (GaussSeidel, Jacobi):
            return None, "algebraic loops are iterated in Python"
        for p in plan.instances:
            for b in [p.typed_outputs] + [x.batch for x in p.early + p.late]:
                for typ in getattr(b, "types", ()):
                    if type_code(typ, p.fmu.fmi) is None:
                        return None, f"{p.name} exchanges {typ} values (carried exactly by the Python loop)"
        lib = library()
        if lib is None:
            return None, f"the compiled loop is unavailable ({unavailable()})"
        return cls(plan, limits, t0, h, offset, every, lib, point), ""

    def _batches(self, batches, fmi: int) -> tuple[int | None, int]:
        """(address of a C array of ``batches``, their number); the manipulated inputs' ops are
        remembered for :meth:`block_end`. A batch of typed values is set from doubles of its own."""
        if not batches:
            return None, 0
        arr = (Batch * len(batches))()
        for i, b in enumerate(batches):
            ops = [Op(j, COPY, self._source(src, si), 1.0, 0.0, None, 0) for j, src, si in b.copies]
            ops += [Op(j, AFFINE, self._source(src, si), a, c, None, 0) for j, src, si, a, c in b.converted]
            manipulated = []
            for j, src, si, base, m in b.manipulated:
                manipulated.append((len(ops), self._source(src, si) if src is not None else None, base, m))
                ops.append(Op(j, CONSTANT, None, 0.0, base, None, 0))
            ops_arr = (Op * max(len(ops), 1))(*ops)
            self._manipulated += [(ops_arr, *x) for x in manipulated]
            x = b.batch
            if hasattr(x, "vrs"):  # doubles
                arr[i] = Batch(
                    ctypes.addressof(x.vrs), x.n, ctypes.addressof(x.values), ctypes.addressof(ops_arr), len(ops)
                )
            else:
                values = self._shadow(x)
                arr[i] = Batch(
                    None, 0, ctypes.addressof(values), ctypes.addressof(ops_arr), len(ops), *self._typed(x, fmi, 5)
                )
            self._keep.append(ops_arr)
        self._keep.append(arr)
        return ctypes.addressof(arr), len(batches)

    def _shadow(self, batch) -> ctypes.Array:
        """The doubles the C loop holds a typed batch's values in."""
        values = self._shadows[id(batch.values)] = (ctypes.c_double * batch.n)()
        self._keep.append(values)
        return values

    def _typed(self, batch, fmi: int, fn: int) -> tuple[int, int]:
        """(address of a C array of the typed groups of ``batch``, their number); ``fn``: the index
        of the FMI function the C loop calls in :meth:`TypedBatch.groups` (4 get, 5 set)."""
        groups = batch.groups()
        arr = (Typed * len(groups))()
        for g, group in enumerate(groups):
            typ, idx, vrs, buf = group[:4]
            where = (ctypes.c_long * len(idx))(*idx)
            arr[g] = Typed(
                type_code(typ, fmi),
                ctypes.cast(group[fn], ctypes.c_void_p),
                ctypes.addressof(vrs),
                len(idx),
                ctypes.addressof(where),
                ctypes.addressof(buf),
            )
            self._keep.append(where)
        self._keep.append(arr)
        return ctypes.addressof(arr), len(groups)

    def _typed_outputs(self, batch) -> tuple[list, ctypes.Array, list]:
        """(values, doubles, conversion per value) of a typed output batch."""
        conv = [None] * batch.n
        for group in batch.groups():
            for j in group[1]:
                conv[j] = group[6]
        return batch.values, self._shadow(batch), conv

    def _source(self, buf, i: int) -> int:
        """The address of value ``i`` of an output buffer (of a typed one: of its doubles)."""
        return _address(self._shadows.get(id(buf), buf), i)

    def _typed_to_c(self) -> None:
        """The typed outputs' values into their doubles (before a block: the C loop starts from them)."""
        for values, doubles, _ in self._typed_outs:
            doubles[:] = values

    def _typed_from_c(self, row: np.ndarray | None = None) -> None:
        """The typed outputs' values from their doubles (or from a logged ``row``), converted as
        the Python loop holds them (int, float)."""
        for values, doubles, conv in self._typed_outs:
            src = doubles if row is None else row[self._columns[id(values)] :]
            for j, c in enumerate(conv):
                values[j] = c(src[j])

    # ---- blocks -------------------------------------------------------------------------
    def block_end(self, k: int, stop: int, next_event: float) -> int:
        """The end (exclusive) of the block that may start at point k: before ``stop``, before the
        first point at or after ``next_event`` (a scheduled event), within :data:`MAX_BLOCK`, and
        while every manipulated input keeps one program of terms; k when no block can start here."""
        k1 = min(stop, k + MAX_BLOCK, first_point_at(next_event, self.t0, self.h, k))
        if k1 <= k:
            return k
        t0, h = self.t0, self.h
        tk = t0 + k * h
        for ops, idx, src, base, m in self._manipulated:
            if m.terms_over(tk, tk) is None:
                return k  # changing form at this very point (an event starts here)
            # the longest block [k, end) over which the manipulation keeps one program: up to the
            # next change (an estimate), by bisection where that estimate is too long (the property
            # is monotone: a sub-interval of an interval with one program has that program)
            good, end = k + 1, min(k1, max(k + 1, first_point_at(m.next_change(tk), t0, h, k + 1)))
            if m.terms_over(tk, t0 + (end - 1) * h) is None:
                bad = end
                while bad - good > 1:
                    mid = (good + bad) // 2
                    if m.terms_over(tk, t0 + (mid - 1) * h) is None:
                        bad = mid
                    else:
                        good = mid
                end = good
            self._program(ops, idx, src, base, m.terms_over(tk, t0 + (end - 1) * h))
            k1 = end
        return k1

    def _program(self, ops, idx: int, src, base: float, terms: list[tuple]) -> None:
        """Set a manipulated input's op: its unmanipulated value (the connection, or the base),
        then the terms."""
        op = ops[idx]
        op.mode, op.src, op.b = (COPY, src, 0.0) if src is not None else (CONSTANT, None, base)
        arr = (Term * max(len(terms), 1))(*[Term(TERM_KINDS[t[0]], *t[1:]) for t in terms])
        self._terms[id(ops), idx] = arr  # kept alive while the op points into it
        op.terms, op.nterms = ctypes.addressof(arr), len(terms)

    def run(
        self,
        k0: int,
        k1: int,
        observers,
        before_replay: Callable[[], None] | None = None,
        stop: list[str] | None = None,
    ) -> int:
        """Run points k0 .. k1-1 and let ``observers`` sample their logged points; raise the Python
        loop's error at a failing point (its index in the exception's ``step``). ``before_replay``
        is called before the observers see a stretch of points (to report what happened in it
        first: the FMUs' log lines, which an MCAP recorder then writes in time order). Returns
        the first point not run: k1, or earlier once ``stop`` (the signal names received) is not
        empty, which is looked at every :data:`BUDGET` of wall time."""
        lib, plan = self.lib, self.c_plan
        k = k0
        while k < k1:
            if self._typed_outs:
                self._typed_to_c()
            code = lib.fp_run(
                ctypes.byref(plan),
                k,
                k1,
                ctypes.byref(self._k),
                ctypes.byref(self._who),
                ctypes.byref(self._batch),
                ctypes.byref(self._status),
                ctypes.byref(self._nrows),
            )
            reached = k1 if code == 0 else self._k.value
            self.points += reached - k
            if self._typed_outs:
                self._typed_from_c()
            if before_replay is not None:
                before_replay()
            self._replay(k, self._nrows.value, observers)
            if code not in (0, 6):
                self._raise(code, reached)
            k = reached
            if stop:
                break
        return k

    def _replay(self, k0: int, nrows: int, observers) -> None:
        """The block's logged points to the observers: point by point through the output buffers
        (restored afterwards) for ``sample``, the rows at once for ``sample_rows``; the recorders
        (``records``) after the others, so that what those report about a point is recorded in
        time order."""
        if not nrows or not observers:
            return
        first = k0 + (-k0) % self.every
        ks = first + self.every * np.arange(nrows, dtype=np.int64)
        ts = self.t0 + ks * self.h  # (each as the Python loop's t0 + k * h)
        rows = np.ctypeslib.as_array(self.rows)[: nrows * self.rowlen].reshape(nrows, self.rowlen)
        for recorders in (False, True):
            group = [o for o in observers if getattr(o, "records", False) == recorders]
            per_point = [o.sample for o in group if not getattr(o, "sample_rows", None)]
            if per_point:
                self._replay_points(ks.tolist(), ts.tolist(), per_point)
            for o in group:
                if getattr(o, "sample_rows", None):
                    try:
                        o.sample_rows(ts, ks, rows, self._column)
                    except BaseException as e:
                        mark_step(e, int(ks[-1]))
                        raise

    def _replay_points(self, ks: list[int], ts: list[float], samplers) -> None:
        """Each logged row through the output buffers to ``samplers``, as the Python loop samples
        its points; the buffers hold the block's last values again afterwards."""
        saved = [bytes(v) for v, _ in self._outs]
        row = ctypes.addressof(self.rows)
        size = ctypes.sizeof(ctypes.c_double)
        rows = np.ctypeslib.as_array(self.rows)
        for r, (k, t) in enumerate(zip(ks, ts)):
            for v, n in self._outs:
                ctypes.memmove(v, row + (r * self.rowlen + self._columns[id(v)]) * size, n * size)
            if self._typed_outs:
                self._typed_from_c(rows[r * self.rowlen : (r + 1) * self.rowlen])
            try:
                for sample in samplers:
                    sample(t, k)
            except BaseException as e:  # e.g. the recording cannot be written: the loop stops at k
                mark_step(e, k)
                raise
        for (v, _), b in zip(self._outs, saved):
            ctypes.memmove(v, b, len(b))
        if self._typed_outs:
            self._typed_from_c()

    def _column(self, buffer) -> int:
        """The row column where an instance's output buffer starts."""
        return self._columns[id(buffer)]

    def _raise(self, code: int, k: int) -> None:
        """Raise, at point k, the error the Python loop raises where the C loop stopped with ``code``."""
        e = self._limit_error(k) if code == 4 else self._instance_error(code, k)
        mark_step(e, k)
        raise e

    def _limit_error(self, k: int) -> BaseException:
        try:
            self.limits.check(self.t0 + k * self.h)
        except Diverged as d:  # (always raised: the C loop found the limit exceeded)
            return d
        return RuntimeError(f"the compiled loop stopped at a limit at point {k} that the check does not see")

    def _instance_error(self, code: int, k: int) -> BaseException:
        """The error of instance ``*who``: 1 a set, 2 a get, 3 a non-finite output, 5 a doStep
        failed, 7 an FMI 3.0 doStep asked to end the run, 8 a non-finite value for an integer."""
        t = self.t0 + k * self.h
        p = self.plan.instances[self._who.value]
        s = self._status.value
        if code in (1, 8):
            batch = (p.early + p.late)[self._batch.value].batch
            if code == 8:  # the first value an integer or Boolean group cannot take, refused by int()
                assert isinstance(batch, TypedBatch)  # (only a typed batch converts into integers)
                doubles = self._shadows[id(batch.values)]
                ints = [j for typ, idx, *_ in batch.groups() if typ != "Float32" for j in idx]
                return _refusal(next(doubles[j] for j in ints if not np.isfinite(doubles[j])))
            return p.fmu.failure(s, f"set of {', '.join(batch.names)}" if hasattr(batch, "vrs") else "set")
        if code == 2:
            return p.fmu.failure(s, f"get of {', '.join(p.outputs.names)}" if self._batch.value == 0 else "get")
        if code == 3:
            try:
                p.check_finite(t)
            except Diverged as d:
                return d
        tt = t + self.c_plan.offset
        try:
            if code == 7:
                raise p.fmu.ended_by_step()
            p.fmu.step_failed(s, tt, p.multiple * self.h)
        except Terminated as ended:  # the instances after it still finish the point's step
            for q in self.plan.instances[self._who.value + 1 :]:
                if k % q.multiple == 0:
                    q.do_step(tt, q.multiple * self.h)
            return ended
        except RuntimeError as failed:
            return failed
