"""What one communication point does: the one description of a step, and the loop over points.

At every communication point t_k = t0 + k h (:meth:`Stepping.point`), in this order:

1. *pace*: wait for wall-clock time (real-time runs only, :class:`~.pacing.Pacer`);
2. *stop*: a stop requested by a signal ends the run here (:class:`~..errors.Stopped`);
3. *manipulate*: manipulators apply parameter events and announce events (:mod:`.events`);
4. *communicate*: the coupling algorithm (:mod:`.algorithms`) sets the inputs of the instances
   due at k (k % multiple == 0, their manipulated inputs through :mod:`.events`) and reads their
   outputs; instances not due hold their last outputs (sample and hold);
5. *limits*: every limit is checked (:class:`~..errors.Diverged` when one is exceeded);
6. *observe*: observers sample t_k (every ``every``-th point);
7. *step*: every due instance does ``doStep(t_k + offset, multiple h)`` with its inputs held; an
   instance asking to end the run (:class:`~..errors.Terminated`) ends it after the others'
   steps of the point.

The last point (k = N) is communicated and observed, not stepped. Blocks of points where
nothing needs Python run in the compiled loop (:class:`~.fastpath.FastPath`), which executes the
same plan with the same steps in the same order (and the event waveforms of
:mod:`..config.event_kinds` as the same terms); :meth:`Stepping.run` hands it every block it takes.
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import Diverged, Stopped, Terminated, mark_step, step_of
from .fastpath import FastPath
from .pacing import Pacer
from .plan import InstancePlan


class Stepping:
    """The points 0..N of one run. ``k``: the point being stepped (where a failure happened)."""

    def __init__(
        self,
        instances: list[InstancePlan],
        communicate: Callable,
        manipulators: list,
        check: Callable[[float], None] | None,
        samplers: list[Callable[[float, int], None]],
        t0: float,
        h: float,
        offset: float,
        every: int,
        nsteps: int,
        point,
        stop: list[str],
        pacer: Pacer | None,
        report: Callable[[], None],
        pending: Callable[[], bool],
    ):
        self.instances, self.communicate, self.check = instances, communicate, check
        self.before = [m.before_step for m in manipulators]
        self.samplers = samplers
        self.t0, self.h, self.offset, self.every, self.nsteps = t0, h, offset, every, nsteps
        self.multirate = any(p.multiple != 1 for p in instances)
        self._point, self.stop = point, stop
        self.pace = pacer.wait if pacer is not None else None
        self.report, self.pending = report, pending
        self.k = 0

    def point(self, k: int) -> bool:
        """Communication point k (steps 1-7 of the module docstring); True at the last one."""
        t = self.t0 + k * self.h
        self._point.value = k
        if self.pace is not None:
            self.pace(t)
        if self.stop:
            raise Stopped(f"stopped by {self.stop[0]} at t = {t:.9g} s")
        for manipulate in self.before:
            manipulate(t)
        due = [p for p in self.instances if k % p.multiple == 0] if self.multirate else self.instances
        self.communicate(t, due)
        if self.check is not None:
            self.check(t)
        if k % self.every == 0:
            for sample in self.samplers:
                sample(t, k)
        if k == self.nsteps:
            return True
        ended = None
        for p in due:
            try:
                p.do_step(t + self.offset, p.multiple * self.h)
            except Terminated as e:  # the others still finish the step
                ended = ended or e
        if ended is not None:
            mark_step(ended, k)
            raise ended
        return False

    def run(self, fast: FastPath | None, next_event: Callable[[], float], observers: list) -> int:
        """Every point from 0 to N, blocks of them in ``fast`` where it takes them (up to the next
        scheduled event, ``next_event()``); returns N. Point 0 is always stepped here, so that the
        observers have seen the start (a recorder has written its first chunk) before any FMU steps."""
        k, N = 0, self.nsteps
        while True:
            if fast is not None and 0 < k < N and not self.stop:
                k1 = fast.block_end(k, N, next_event())
                if k1 > k:  # points k .. k1-1 in the compiled loop (fewer once a stop is requested)
                    k = self.k = fast.run(k, k1, observers, self.report, self.stop)
                    continue
            self.k = k
            if self.point(k):
                return k
            k = self.k = k + 1
            if self.pending():
                self.report()

    def end_point(self, e: Terminated, samplers: list[Callable[[float, int], None]]) -> int:
        """The last point of a run an FMU ended at point ``e.step``: the point its step reached
        (read and observed) where that step was completed, else ``e.step``."""
        k = step_of(e, self.k)
        t1 = self.t0 + (k + 1) * self.h
        if e.time >= t1 + self.offset - 1e-6 * self.h:  # the step was completed
            try:
                for p in self.instances:
                    p.read(t1)
                if (k + 1) % self.every == 0:
                    for sample in samplers:
                        sample(t1, k + 1)
                k += 1
            except (Diverged, RuntimeError):  # the end point cannot be read: the run ends at the last one
                pass
        return k
