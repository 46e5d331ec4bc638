"""The size of a run's recording, estimated before the first step, and the bound on it.

A recording holds one message per logged instance per logged step, each with the time and the
instance's logged outputs. On disk (zstd chunks, see :mod:`.mcap_log`) that is about
:data:`BYTES_PER_VALUE` per value for each encoding: the shipped Lantto hammer run (30,001 samples
of 46 values) is 12.3 MB in JSON, 8.9 bytes per value, and 6.1 bytes per value in CDR (8-byte
doubles, compressed); noisier signals compress less.
"""

from __future__ import annotations

from ..errors import UserError
from ..observe.observer import Channel
from .runfile import RunConfig

BYTES_PER_VALUE = {"cdr": 6.1, "json": 9.0}  # [B] per logged number on disk, measured (see above)


def logged_values(nsteps: int, every: int, channels: list[Channel]) -> tuple[int, int]:
    """(samples, values) a run of ``nsteps`` steps logging every ``every``-th one writes."""
    samples = nsteps // every + 1
    per_sample = sum(1 + len(c.names) + len(c.extra_names) for c in channels)  # "t" in every message
    return samples, samples * per_sample


def check_recording_size(cfg: RunConfig, nsteps: int, channels: list[Channel]) -> float:
    """The estimated recording size [GB]; a :class:`UserError` above ``[output] max_gigabytes``."""
    samples, values = logged_values(nsteps, cfg.log_every, channels)
    gb = values * BYTES_PER_VALUE[cfg.log_encoding] / 1e9
    if gb > cfg.max_gigabytes:
        raise UserError(
            f"{cfg.file}: the run would log {samples:,} samples x {values // samples} values = {values:.3g} values, "
            f"an estimated {gb:.3g} GB of MCAP, above [output] max_gigabytes = {cfg.max_gigabytes:g}; log fewer "
            f"variables ([log] variables), less often ([log] every), a shorter run, or raise max_gigabytes"
        )
    return gb
