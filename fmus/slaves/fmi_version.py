"""FMI version of this bundle's slaves: 2 (pythonfmu) or 3 (pythonfmu3).

The build writes this file into each FMU's bundle (``amb-cosim build --fmi 3``); the copy in
the source tree says 2.
"""

FMI = 2
