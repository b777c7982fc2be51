"""Type stubs of the ppsmc module."""

from os import PathLike
from typing import Any, Dict, List, Optional, Union

import numpy as np
import numpy.typing as npt

from . import laws as laws

__version__: str

class ScenarioError(ValueError):
    """An invalid scenario or sweep (the CLI's exit code 2).

    ``str(e)`` is the CLI's message ``file:line: key `path`: message``."""

    source_name: str
    line: Optional[int]
    key: Optional[str]
    detail: str

class StepError(ValueError):
    """A law step that cannot be computed; ``index`` is the failed element of
    ``step_many`` (None for ``step``)."""

    index: Optional[int]

class Scenario:
    """A validated scenario, ready to run (the checks of ``ppsmc run``)."""

    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> "Scenario":
        """A scenario from TOML text; ``source`` names it in error messages."""
    @staticmethod
    def from_dict(d: Dict[str, Any], source: str = "<dict>") -> "Scenario":
        """A scenario from a dict shaped like the TOML file (``tomllib.load``'s);
        validated as its TOML text (``dict_to_toml``), whose lines errors give."""
    @staticmethod
    def dict_to_toml(d: Dict[str, Any]) -> str:
        """The TOML text ``from_dict`` validates."""
    @property
    def name(self) -> str: ...
    @property
    def controllers(self) -> List[str]:
        """The controller keys, in file order."""
    def run(self) -> "Result":
        """Every controller on every feasible initial condition (``ppsmc run``),
        without the GIL."""

class Result:
    """What ``Scenario.run()`` gives."""

    @property
    def metrics(self) -> Dict[str, Dict[str, Any]]:
        """Entry key -> the metrics.json entry (label, x0, k0, J_u, J_peak, J_viol,
        IAE, ISE, peak_u, violation_intervals, reaching_time, exited,
        left_envelope_at, time_outside, duration, rise_time, settling_time,
        overshoot, peak_time, settling_time_rho_inf, steady_state_error, stop,
        stop_description)."""
    @property
    def metrics_file(self) -> Dict[str, Any]:
        """The whole metrics.json (scenario, controllers, infeasible_initial)."""
    def metrics_json(self) -> str:
        """metrics.json's text, byte for byte as ``ppsmc run`` writes it."""
    @property
    def names(self) -> List[str]:
        """The entry keys (``KEY`` and ``KEY@x0=...``), in order."""
    def trace(self, name: str) -> Dict[str, npt.NDArray[Any]]:
        """t, e1, e2, u, u_unsat, s, xi (NaN where absent), rho, gain (float64),
        region (uint8: 0 inner, 1 outer), saturated (bool), d (float64)."""
    def to_pandas(self, name: str) -> Any:
        """The trace as a pandas DataFrame (needs pandas)."""

def check(scenario: Scenario) -> Dict[str, Any]:
    """The ``ppsmc check SCENARIO --json`` report as a dict (``setup``, ``conditions``,
    ``bounds``, ``runs``, ...) plus ``exit_code`` (0: every condition holds and no bound is
    broken, 1 otherwise), computed without the GIL."""

def load(path_or_name: Union[str, "PathLike[str]"]) -> Scenario:
    """A scenario file or a built-in scenario name, as ``ppsmc run NAME`` loads it."""

def sweep(
    path: Union[str, "PathLike[str]"],
    threads: Optional[int] = None,
    progress: bool = True,
) -> Dict[str, Any]:
    """Runs a sweep file in memory (without the GIL, on a pool of ``threads``
    workers, default one per core; progress on stderr) and returns ``{"runs":
    {column: array}, "summary": dict, "sweep": dict, "traces": {index: trace},
    "threads": int, "seconds": float}``: runs.csv's columns (integers as uint64 when
    no cell is empty, absent numbers NaN, ``stop`` as str), summary.json, sweep.json
    and the traces the file lists (as ``Result.trace``). Identical for any thread
    count."""
