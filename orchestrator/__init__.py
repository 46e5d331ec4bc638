"""Loading (SSP), stepping (fixed-step master), recording (MCAP, progress) and the CLI.

``engine/`` is the generic co-simulation engine (knows no machine, no FMU of ours); ``amb/`` is
the AMB application layer on top of it; ``cli.py`` wires both into the ``amb-cosim`` command.
Every CLI feature is a plain function first: :func:`.engine.run.run_file`,
:func:`.engine.readback.info`, :func:`.amb.plot.plot_run`, :func:`amb_cosim.fmus.packaging.builder.build`.
"""
