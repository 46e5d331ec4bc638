"""Rotor finite elements: a shaft drawing (sections, disks, stations) to the modal rotor data
of :class:`..rotor.RotorModel` (Lantto 1999 Sec 2.3: FEM, free-free modes, a few retained)."""
