"""What the AMB layer adds to a run (:class:`~amb_cosim.orchestrator.engine.run.Extensions`):
where our FMUs come from, the levitated start, saturation and contact events, AMB run statistics."""
