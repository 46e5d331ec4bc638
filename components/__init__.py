"""Pure-Python physics and control of AMB rotor systems (no FMI, no orchestration).

Every module here uses relative imports only, so the package can be bundled under a unique
name inside an FMU's resources without clashing with an installed copy.

Channel order wherever a 4-vector is used: ``1x, 2x, 1y, 2y`` (bearing/sensor end 1 or 2,
radial axis x or y). Signs: displacements, velocities and forces are positive along +x / +y.
"""

CHANNELS = ("1x", "2x", "1y", "2y")
