"""ppsmc from Python: prescribed-performance sliding-mode control scenarios, runs,
sweeps and the control laws, on the Rust engine of the ``ppsmc`` command.

>>> import ppsmc
>>> res = ppsmc.load("paper-second-order").run()
>>> sorted(res.metrics)
['non_ppf', 'ppf']

``ppsmc.check(scenario)`` gives the ``check --json`` report as a dict (plus its
``exit_code``).
"""

from ._ppsmc import (
    Result,
    Scenario,
    ScenarioError,
    StepError,
    __version__,
    check,
    load,
    sweep,
)
from . import laws

__all__ = [
    "Result",
    "Scenario",
    "ScenarioError",
    "StepError",
    "__version__",
    "check",
    "laws",
    "load",
    "sweep",
]
