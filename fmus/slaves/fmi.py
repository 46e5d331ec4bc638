"""The FMI binding our slaves are written against, for FMI 2.0 (pythonfmu) or 3.0 (pythonfmu3).

Names: ``SlaveBase`` (Fmi2Slave / Fmi3Slave), ``Causality``, ``Variability``, ``Status``,
``Real`` (FMI 2 Real / FMI 3 Float64), ``Boolean``, ``String``. Which one is taken is fixed per
bundle by :mod:`.fmi_version`.
"""

from .fmi_version import FMI

if FMI == 3:
    from pythonfmu3 import Boolean, String
    from pythonfmu3 import Float64 as Real
    from pythonfmu3 import Fmi3Causality as Causality
    from pythonfmu3 import Fmi3Slave as SlaveBase
    from pythonfmu3 import Fmi3Variability as Variability
    from pythonfmu3.enums import Fmi3Status as Status
else:
    from pythonfmu import Boolean, Real, String
    from pythonfmu import Fmi2Causality as Causality
    from pythonfmu import Fmi2Slave as SlaveBase
    from pythonfmu import Fmi2Variability as Variability
    from pythonfmu.enums import Fmi2Status as Status

__all__ = ["FMI", "Boolean", "Causality", "Real", "SlaveBase", "Status", "String", "Variability"]
