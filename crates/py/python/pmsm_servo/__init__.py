"""pmsm-servo from Python: position control of PMSM servo drives with sliding-mode controllers.

Everything here calls the project's Rust crates, the same code as the ``pmsm`` command:

* :func:`scenario` loads a built-in scenario or a TOML file with ``--set``-style overrides
  (errors: :class:`ScenarioError`, with the key path, line and column);
  :meth:`Scenario.run` returns the traces (the CSV columns as numpy arrays) and metrics.
* :func:`sweep` and :func:`tune` run robustness sweeps and gain tuning.
* :class:`SlidingMode`, :class:`Pid`, :class:`Cascade`, :class:`SuperTwisting`: the
  controllers, one sample per :meth:`Controller.update`.
* :mod:`pmsm_servo.gym`: Gymnasium environments (``pmsm_servo/Position-v0``).

Units are SI throughout: rad, rad/s, rad/s², A, V, N·m, s.
"""

from ._native import (
    Cascade,
    Command,
    ConfigError,
    Controller,
    Pid,
    RunResult,
    Scenario,
    ScenarioError,
    SimulationError,
    SlidingMode,
    SuperTwisting,
    SweepResult,
    Telemetry,
    TuneResult,
    __version__,
    builtins,
    scenario,
    sweep,
    tune,
)

__all__ = [
    "Cascade",
    "Command",
    "ConfigError",
    "Controller",
    "Pid",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "SlidingMode",
    "SuperTwisting",
    "SweepResult",
    "Telemetry",
    "TuneResult",
    "__version__",
    "builtins",
    "scenario",
    "sweep",
    "tune",
]
