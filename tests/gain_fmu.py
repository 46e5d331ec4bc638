"""Source of ``Gain``, a small pythonfmu FMU the tests build: y = k u + b (direct feedthrough) and a
String output tagged = tag + "!"."""

import textwrap

GAIN = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String

    _PINS = []


    class Gain(Fmi2Slave):
        """y = k u + b."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            _PINS.append(globals())        # pythonfmu 0.7 loader work-around (see fmus/packaging/bundle.py)
            self.u, self.k, self.b = 0.0, 1.0, 0.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
            self.register_variable(Real("b", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
            self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.k * self.u + self.b))
            self.tag = "a"
            self.register_variable(String("tag", causality=Fmi2Causality.input))
            self.register_variable(String("tagged", causality=Fmi2Causality.output, getter=lambda: self.tag + "!"))

        def do_step(self, t, h):
            return True


    _GLOBALS_PIN = globals()
''')
