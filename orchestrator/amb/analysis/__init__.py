"""Offline analyses of an AMB system and their pictures: the linear loop (analyze), describing
functions (describe), unbalance response and balancing, the rotor FEM, run plots, servo design."""
