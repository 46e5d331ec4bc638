"""The schema of a machine folder's ``machine.toml`` (pydantic): the tables every machine may have,
checked when the folder is read; a study's own tables (a benchmark's settings, published
figures) are kept as they are and read by that study.

Units SI; frequencies of the analysis and balancing in Hz.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

#: data roles a machine may have; our FMUs need rotor and actuator, controllers, compensator;
#: ``plant``: a plant model of its own (the MBC500 voltage-input model), ``servo``: its state feedback;
#: ``lti_plant``: a linear benchmark plant (its model name and parameters), ``design``: a controller
#: design file (export-controller's .toml with its [export] settings)
ROLES = ("rotor", "actuator", "controllers", "compensator", "plant", "servo", "lti_plant", "design")

FileName = Annotated[str, Field(min_length=1)]
Frequency = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Table(BaseModel):
    model_config = ConfigDict(
        strict=True, extra="forbid", frozen=True, populate_by_name=True, use_attribute_docstrings=True
    )


class DataFiles(_Table):
    """``[data]``: the machine's data files by role (TOML files in the folder, SI units)."""

    rotor: FileName | None = None
    """Modal rotor: M, K, D, G, B_b, C_S, B_bal, gravity load, retainer (Lantto 1999, Eq 8)."""
    actuator: FileName | None = None
    """Power amplifier and electromagnets: supply, linear and nonlinear magnet data."""
    controllers: FileName | None = None
    """Position-controller designs, one table each (factors, matrices or transfer functions)."""
    compensator: FileName | None = None
    """Unbalance compensator: filter, update interval, gain bands."""
    plant: FileName | None = None
    """A plant model of the machine's own (the MBC500's voltage-input model)."""
    servo: FileName | None = None
    """The state feedback of such a plant (written by ``amb-cosim design-servo``)."""
    lti_plant: FileName | None = None
    """A linear benchmark plant: its model name and parameters."""
    design: FileName | None = None
    """A controller design file with its ``[export]`` settings (written by ``amb-cosim design``)."""


class ControllerStart(_Table):
    """``[controller]``: start values of the controller and compensator FMUs."""

    design: str | None = None
    """The design of ``controllers`` the controller FMU runs by default."""
    sample_period: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    """[s] The controller's and compensator's sample period."""


class AnalysisSettings(_Table):
    """``[analysis]``: what ``amb-cosim analyze`` looks at."""

    max_speed: Frequency = 0.0
    """[Hz] The highest speed analysed (with 0 Hz)."""
    nyquist_frequencies: list[Frequency] = []
    """[Hz] Frequencies of the numerical ranges drawn in the generalized Nyquist diagram (default: 12, log-spaced)."""
    bending_band: Annotated[list[Frequency], Field(min_length=2, max_length=2)] | None = None
    """[Hz] Band of the structured diagram around the first bending mode (leave out for a rigid rotor)."""


class BalanceSettings(_Table):
    """``[balance]``: defaults of ``amb-cosim balance``."""

    from_: Frequency | None = Field(None, alias="from")
    """[Hz] The lowest speed used (default 0)."""
    to: Frequency | None = None
    """[Hz] The highest speed used (default: all)."""
    modes: Annotated[int, Field(ge=1)] | None = None
    """Modes in the influence matrix (default: every mode of the rotor)."""


class LimitSettings(_Table):
    """``[limits]``: default divergence limits of runs with this machine's rotor FMU."""

    clearance_multiple: Annotated[float, Field(gt=0)] | None = None
    """Stop a run where ``|y_*|`` or ``|p_*|`` exceeds this multiple of the retainer clearance."""


class FmuSettings(_Table):
    """``[fmus]``: what the machine's FMUs say of themselves."""

    default_experiment: FileName | None = None
    """A run file of this folder whose start time, stop time and step are the FMUs'
    ``DefaultExperiment`` (what a tool runs when told nothing else); carried and hashed with the data."""


class MachineDoc(BaseModel):
    """A machine folder's ``machine.toml``: its name, data files and the settings of our FMUs and
    commands. Other tables are a study's own settings (``[design]`` of ``amb-cosim design``,
    ``[benchmark]``, ``[lmi]``, ...), read by that study."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True, use_attribute_docstrings=True)

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9._-]{0,99}$")] | None = None
    """The machine's name (default: the folder's); names its FMU cache folder, so it is a plain
    name: letters, digits, ``.``, ``_`` and ``-``, not starting with ``.``."""
    description: str = ""
    """One line on the machine and its sources."""
    data: DataFiles = DataFiles()
    """The data files by role."""
    controller: ControllerStart = ControllerStart()
    """Start values of the controller and compensator FMUs."""
    analysis: AnalysisSettings = AnalysisSettings()
    """Settings of ``amb-cosim analyze``."""
    balance: BalanceSettings = BalanceSettings()
    """Defaults of ``amb-cosim balance``."""
    limits: LimitSettings = LimitSettings()
    """Default divergence limits."""
    fmus: FmuSettings = FmuSettings()
    """What the machine's FMUs declare (their default experiment)."""
    design: dict[str, Any] | None = None
    """Settings of ``amb-cosim design``: ``method`` (``two_loop_mixsyn``, ``robust_pd`` or ``acker``) and its keys."""
