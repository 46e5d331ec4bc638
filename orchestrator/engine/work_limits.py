"""Bounds on the work a file may ask for, checked before anything is allocated: a typo of a few
zeros (``n = 100000000``) is one line naming the option that allows more, not hours of work or
a process the kernel kills. Every command that reads such a file has that option; these are
the defaults. (A light module: the CLI reads it while building its help.)"""

#: points of a sweep (``amb-cosim sweep --max-points``)
SWEEP_POINTS = 1_000_000
#: finite elements of a shaft, all sections together (``amb-cosim rotor-fem --max-elements``;
#: the dense eigenproblem grows with their cube: 400 elements take seconds, 1500 minutes)
SHAFT_ELEMENTS = 400
#: variables of one FMU's modelDescription (``--max-variables`` of the commands that load FMUs)
FMU_VARIABLES = 100_000
