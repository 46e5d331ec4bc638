"""Loading (SSP), stepping (fixed-step master), recording (MCAP, progress) and the CLI.

Every CLI feature is a plain function here first: :func:`orchestrator.run.run_file`,
:func:`orchestrator.readback.info`, :func:`orchestrator.plot.plot_run`, :func:`fmus.build.build`.
"""

__version__ = "0.1.0"
