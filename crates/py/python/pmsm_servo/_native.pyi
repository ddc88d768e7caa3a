"""Type stubs of the Rust extension pmsm_servo._native (re-exported by pmsm_servo).

Units are SI throughout: rad, rad/s, rad/s², A, V, N·m, kg·m², s.
"""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, "os.PathLike[str]"]
_Value = Union[bool, int, float, str, Sequence[Any], Mapping[str, Any]]
Float64Array = npt.NDArray[np.float64]

class ScenarioError(ValueError):
    """A bad scenario, spec or override; ``str(e)`` is the ``pmsm`` command's message
    (``FILE:LINE:COL: `key.path`: what is wrong`` and a source snippet)."""

    path: str
    """Dotted key path, e.g. ``motor.j`` or ``controllers[1].switching.q`` ('' if none)."""
    line: Optional[int]
    """1-based line in the document (None if unknown, e.g. a ``set`` override)."""
    column: Optional[int]
    """1-based column, in characters."""
    file: str
    """The document's name: its path, or ``scenarios/fig3.toml`` for a built-in."""
    reason: str
    """What is wrong and what was expected."""
    snippet: str
    """The source line with a caret, or ``(value from --set motor.j=-1.0)``."""

class SimulationError(RuntimeError):
    """A run that stopped: it diverged or its controller faulted (``pmsm run`` exits 1)."""

    time: float
    """Simulated time at which the run stopped, s."""
    kind: str
    """``'diverged'`` or ``'controller_fault'``."""
    fault: int
    """The controller's fault bits (0 for a divergence)."""
    controller: str
    """The name of the controller whose run stopped."""
    reason: str

class ConfigError(ValueError):
    """An invalid controller gain or option."""

    field: str
    """The field as the Rust error names it: ``switching.q``, ``c``, ``ts``, ..."""
    reason: str

def builtins(kind: str = "scenario") -> List[str]:
    """Names of the built-in scenarios (``kind="scenario"``), sweeps (``"sweep"``) or tuning
    specs (``"tune"``)."""

def scenario(name_or_path: _Path, set: Optional[Mapping[str, _Value]] = None) -> "Scenario":
    """Loads a scenario as ``pmsm run`` does: a built-in name (``fig3``, ``fig3-drive``, ...)
    or a TOML file (a path ending in ``.toml`` or containing ``/``). ``set`` maps key paths
    to values like ``--set KEY=VALUE`` (``{"motor.j": 2e-3, "controllers[0].k": 10.0}``).

    Raises ScenarioError with the key path, line and column."""

class Scenario:
    """A scenario read, overridden and validated exactly as ``pmsm run FILE --set ...``."""

    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def file(self) -> str:
        """The document's name in messages."""
    @property
    def controllers(self) -> List[str]:
        """The controllers' names, in order."""
    @property
    def ts(self) -> float:
        """Position sample period T_s, s."""
    @property
    def duration(self) -> float:
        """Simulated duration, s."""
    @property
    def drive(self) -> bool:
        """True for the dq drive model, False for the paper's ideal current source."""
    @property
    def overrides(self) -> List[str]:
        """The overrides applied, as ``KEY=VALUE`` arguments."""
    def to_toml(self) -> str:
        """The scenario as TOML, overrides written in, comments kept."""
    def with_set(self, set: Mapping[str, _Value]) -> "Scenario":
        """A new scenario with these overrides applied after the existing ones."""
    @overload
    def run(self, controller: None = None) -> List["RunResult"]: ...
    @overload
    def run(self, controller: Union[str, int]) -> "RunResult": ...
    def run(self, controller: Union[str, int, None] = None) -> Union[List["RunResult"], "RunResult"]:
        """Runs every controller (in parallel, GIL released) or only ``controller`` (name
        or index). Raises SimulationError (with ``.time``, s) on divergence or a
        controller fault."""

class RunResult:
    """One controller's run, as ``pmsm run`` writes it."""

    controller: str
    """The controller's name."""
    trace: Dict[str, Float64Array]
    """The CSV trace's columns (same names and order; ``pandas.DataFrame(r.trace)`` is the
    CSV file): ``t`` s, ``theta_ref`` rad, ``theta`` rad, ``omega`` rad/s, ``iq_ref`` A (i_q*
    as sent, after both limits), ``iq`` A, ``s`` rad/s, ``e_hat`` A, ``omega_ref`` rad/s,
    ``load_torque`` N·m; in a drive also ``id`` A, ``ud`` V, ``uq`` V, ``theta_meas`` rad,
    ``omega_meas`` rad/s. NaN where a quantity does not apply (an empty CSV cell)."""
    metrics: Dict[str, Any]
    """This controller's entry of metrics.json (IAE rad·s, settling times s, ...)."""

def sweep(
    spec: _Path,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    jobs: Optional[int] = None,
    shard: Union[str, Tuple[int, int], None] = None,
    out: Optional[_Path] = None,
    plots: bool = False,
) -> "SweepResult":
    """Runs a robustness sweep as ``pmsm sweep`` (``spec``: a built-in such as
    ``fig3-robust`` or a spec file; ``shard``: ``"K/M"`` or ``(K, M)``; ``out``: keep the
    files there). GIL released; Ctrl-C stops it and raises KeyboardInterrupt."""

class SweepResult:
    runs: Dict[str, np.ndarray]
    """runs.csv column by column: int64, bool, float64 (NaN for an empty cell) or object
    (str) arrays."""
    summary: Optional[Dict[str, Any]]
    """summary.json (None for a shard)."""
    summary_markdown: str
    rows: int
    diverged: int
    invalid: int
    elapsed: float
    """Wall time, s."""
    out: Optional[str]
    files: List[str]

def tune(
    spec: _Path,
    jobs: Optional[int] = None,
    seed: Optional[int] = None,
    max_evals: Optional[int] = None,
    max_time: Optional[float] = None,
    out: Optional[_Path] = None,
) -> "TuneResult":
    """Tunes one controller's gains as ``pmsm tune`` (``spec``: a built-in such as
    ``fig3-drive-adaptive`` or a spec file; ``max_time`` in s). GIL released; Ctrl-C stops
    it and raises KeyboardInterrupt (nothing written)."""

class TuneResult:
    paths: List[str]
    """Gain key paths, in spec order."""
    start: Dict[str, float]
    best: Dict[str, float]
    start_objective: float
    best_objective: float
    history: Dict[str, np.ndarray]
    """history.csv column by column: eval, generation, objective, best, failed_samples and
    one column per gain path."""
    generations: int
    stopped_by_time: bool
    search_seconds: float
    summary: str
    """comparison.md."""
    comparison: Dict[str, Any]
    """comparison.json."""
    tuned_toml: str
    """tuned.toml (``pmsm_servo.scenario()`` and ``pmsm run`` accept it)."""
    out: Optional[str]
    files: List[str]

class Telemetry:
    """Internal signals of one update; None where the controller has no such quantity."""

    s: Optional[float]
    """Sliding variable s = C e + ė (eq. 38), rad/s."""
    e_hat: Optional[float]
    """Adaptive switching gain Ê (eq. 35), A."""
    u_eq: Optional[float]
    """Equivalent control (eq. 39), A."""
    u_sw: Optional[float]
    """Switching term, A."""
    u_ks: Optional[float]
    """Proportional reaching term K·s, A (u_eq + u_sw + u_ks = command before the limit)."""
    p: Optional[float]
    """PID/PI proportional part, A."""
    i: Optional[float]
    """Integral part, A."""
    d: Optional[float]
    """Derivative part, A."""

class Command:
    """The output of one Controller.update."""

    iq_ref: float
    """q-axis current command i_q*, A (0 on a fault)."""
    saturated: bool
    """The unlimited command exceeded the output limit and was clipped."""
    fault: int
    """Fault bits: 1 non-finite input, 2 input beyond bounds, 4 non-finite state,
    8 following error, 16 overspeed, 32 stale measurement."""
    telemetry: Telemetry

class Controller:
    """A position controller, one ``update`` per sample period ``ts`` (s)."""

    @property
    def ts(self) -> float: ...
    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str:
        """cascade, pid, sliding_mode or super_twisting."""
    @property
    def config(self) -> Dict[str, Any]:
        """The keys of its ``[[controllers]]`` table."""
    def update(
        self,
        theta_ref: float,
        omega_ref: float,
        alpha_ref: float,
        theta: float,
        omega: float,
        i_d: Optional[float] = None,
        i_q: Optional[float] = None,
    ) -> Command:
        """One sample: reference θ_d rad, θ̇_d rad/s, θ̈_d rad/s², measured θ rad, ω rad/s
        (and i_d, i_q A in a drive) → i_q* A with telemetry. Never raises: a bad input gives
        0 A and a fault bit."""
    def reset(self) -> None:
        """Clears the dynamic state; keeps the configuration."""
    def telemetry(self) -> Telemetry:
        """The internal signals of the last update."""
    def to_toml(self) -> str:
        """The configuration as a ``[[controllers]]`` table."""

class SlidingMode(Controller):
    """Sliding-mode family (paper eqs. 35–42). Keyword gains are the keys of a
    ``kind = "sliding_mode"`` table: ``c`` (1/s), ``k`` (A·s/rad), ``switching``
    (``{"kind": "sign", "q": A}``, ``saturation``, ``power_rate``,
    ``{"kind": "adaptive", "gamma": ...}``), ``model`` (``j`` kg·m², ``b`` N·m·s/rad, ``kt``
    N·m/A, ``tl`` N·m), ``limit`` (``{"max": A}``), ``bounds``. Raises ConfigError."""

    def __init__(self, ts: float, name: Optional[str] = None, **gains: Any) -> None: ...
    @staticmethod
    def paper_adaptive(ts: float) -> "SlidingMode":
        """Adaptive two-phase VSC, eq. 42 (C = 100, K₃ = 5, γ = 2000)."""
    @staticmethod
    def paper_cvsc(ts: float) -> "SlidingMode":
        """Conventional VSC, eq. 40 (C = 100, Q₁ = 40 A)."""
    @staticmethod
    def paper_two_phase(ts: float) -> "SlidingMode":
        """Two-phase VSC, eq. 41 (C = 100, Q₂ = 10 A, K₂ = 0.5 A·s/rad)."""
    @property
    def e_hat(self) -> Optional[float]:
        """Ê, A (None unless adaptive)."""

class Pid(Controller):
    """PID (paper Fig. 6 baseline; defaults 200 A/rad, 10 A/(rad·s), 10 A·s/rad). Keys of a
    ``kind = "pid"`` table: ``kp``, ``ki``, ``kd``, ``tf`` s, ``derivative_on``,
    ``anti_windup``, ``limit``, ``bounds``."""

    def __init__(self, ts: float, name: Optional[str] = None, **gains: Any) -> None: ...

class Cascade(Controller):
    """P-position / PI-speed cascade (paper Fig. 3 baseline; defaults 10 1/s; 5 A·s/rad,
    50 A/rad). Keys of a ``kind = "cascade"`` table: ``kp_pos``, ``kp_speed``, ``ki_speed``,
    ``speed_feedforward``, ``speed_limit`` rad/s, ``anti_windup``, ``limit``, ``bounds``."""

    def __init__(self, ts: float, name: Optional[str] = None, **gains: Any) -> None: ...

class SuperTwisting(Controller):
    """Super-twisting SMC (Levant 2003). Keys of a ``kind = "super_twisting"`` table:
    ``c`` 1/s, ``model``, ``k1`` A·(s/rad)^½, ``k2`` A/s, ``limit``, ``bounds``."""

    def __init__(self, ts: float, name: Optional[str] = None, **gains: Any) -> None: ...
    @staticmethod
    def paper_comparison(ts: float) -> "SuperTwisting":
        """C = 100, Table 1 model, Levant's gains for a 1000 A/s disturbance rate."""
