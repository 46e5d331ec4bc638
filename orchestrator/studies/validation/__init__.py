"""``amb-cosim validate``: every number of the source documents that the models can produce,
recomputed from the shipped machines, beside the printed value, with a verdict and, where it
differs, the reason (see :mod:`.rows` for the verdicts, :mod:`.report` for the page)."""
