"""ppsmc from Python: prescribed-performance sliding-mode control scenarios, runs,
sweeps and the control laws, on the Rust engine of the ``ppsmc`` command.

>>> import ppsmc
>>> res = ppsmc.load("paper-second-order").run()
>>> sorted(res.metrics)
['non_ppf', 'ppf']

``ppsmc.check`` (the ``check --json`` analysis) is coming: it is being moved into the
engine library.
"""

from ._ppsmc import (
    Result,
    Scenario,
    ScenarioError,
    StepError,
    __version__,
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
    "laws",
    "load",
    "sweep",
]
