"""``Fault``: a pythonfmu FMU that misbehaves on purpose from ``t_fault`` on, by ``mode``:
1 raises in do_step, 2 returns False from do_step (pythonfmu: fmi2Discard with the Terminated
status, the FMU ending the run), 3 outputs NaN, 4 calls os._exit(7), 5 logs: a line of status OK
("step from <t>") at every step, from ``t_fault`` on a Warning ("above the limit at <t>") too.
Output y = amplitude (a force fed to our rotor), input u is read and ignored."""

import textwrap
from pathlib import Path

from conftest import build_python_fmu

SOURCE = textwrap.dedent("""
    import math
    import os

    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
    from pythonfmu.enums import Fmi2Status

    _PINS = []


    class Fault(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            _PINS.append(globals())          # pythonfmu 0.7 loader work-around (see fmus/packaging/bundle.py)
            self.u, self.y, self.mode, self.t_fault, self.amplitude = 0.0, 0.0, 0, 0.0, 1.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))
            self.register_variable(Integer("mode", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
            self.register_variable(Real("t_fault", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
            self.register_variable(Real("amplitude", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))

        def do_step(self, t, h):
            self.y = self.amplitude
            if self.mode == 5:
                self.log(f"step from {t:.6g}")
                if t >= self.t_fault:
                    self.log(f"above the limit at {t:.6g}", Fmi2Status.warning)
                return True
            if t < self.t_fault or self.mode == 0:
                return True
            if self.mode == 1:
                raise RuntimeError("injected fault: do_step raises")
            if self.mode == 2:
                return False
            if self.mode == 3:
                self.y = math.nan
                return True
            if self.mode == 4:
                os._exit(7)
            return True


    _GLOBALS_PIN = globals()
""")


def build(dest: Path) -> Path:
    return build_python_fmu(SOURCE, "amb_test_fault", dest, "Fault")
