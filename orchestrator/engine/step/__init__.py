"""How a run steps: the step plan, the coupling algorithms, run events, limits, settling, the
master loop and its compiled twin that executes the same plan."""
