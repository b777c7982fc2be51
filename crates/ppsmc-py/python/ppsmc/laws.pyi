"""Type stubs of ppsmc.laws."""

from typing import Any, Dict, Optional, Union

import numpy.typing as npt

ArrayLike = Union[float, npt.ArrayLike]

class Output:
    """One step's command and diagnostics."""

    u: float
    u_unsat: float
    s: float
    xi: Optional[float]
    rho: float
    gain: float
    region: int
    saturated: bool

class _Law:
    def __init__(
        self,
        *,
        rho0: float,
        rho_inf: float,
        k0: float,
        k1: float,
        gamma: float,
        eps0: float,
        eps: float,
        lambda_: Optional[float] = None,
        lam: Optional[float] = None,
        c: Optional[float] = None,
        inner: Optional[Dict[str, Any]] = None,
        inner_lambda: Optional[float] = None,
        sign: Union[str, Dict[str, Any], None] = None,
        u_max: Optional[float] = None,
    ) -> None: ...
    def step(
        self, t: float, e1: float, e2: float = 0.0, f: float = 0.0, g: float = 1.0
    ) -> Output:
        """One step, continuing the running state."""
    def step_many(
        self,
        t: ArrayLike,
        e1: ArrayLike,
        e2: Optional[ArrayLike] = None,
        f: Optional[ArrayLike] = None,
        g: Optional[ArrayLike] = None,
    ) -> Dict[str, npt.NDArray[Any]]:
        """A loop of ``step`` over arrays (scalars broadcast) in one call: u,
        u_unsat, s, xi (NaN where absent), rho, gain, region, saturated."""
    def reset(self) -> None:
        """Forgets the running state."""
    @property
    def steps(self) -> int: ...
    @property
    def tube_entry(self) -> Optional[float]: ...

class Barrier(_Law):
    """s = e2 + c xi, xi = erfinv(e1 / rho)."""

class AsWritten(_Law):
    """s = e2 + c e1 / rho (the paper's law as written)."""

class NonPpf(_Law):
    """s = e2 + c e1 (the non-PPF baseline)."""

class FirstOrder(_Law):
    """The first-order PPF-aware law on xi = erfinv(x / rho)."""
