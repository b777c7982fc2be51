"""The control laws for your own simulation loops.

Each class takes keyword arguments only: ``rho0``, ``rho_inf``, ``lambda_`` (or
``lam``), ``c`` (the second-order laws), ``k0``, ``k1``, ``gamma``, ``eps0``, ``eps``,
the inner law as ``inner={"kind": "gaussian", "lambda": ...}`` (or
``{"kind": "mixed_power", "a": ..., "b": ..., "alpha": ...}``) or ``inner_lambda=``
(Gaussian), ``sign`` (``"hard"`` by default, or e.g. ``{"kind": "smooth", "delta":
0.01}``; also ``saturation`` and ``tanh``) and ``u_max`` (default: unsaturated).

A law keeps a running state (steps taken, the first entry into the tube |s| <= eps,
the envelope's memo): ``step`` and ``step_many`` continue it, ``reset()`` forgets it.
``step_many(t, e1, e2, f, g)`` over arrays is exactly a loop of ``step`` over the same
values, in one call.
"""

from ._ppsmc import AsWritten, Barrier, FirstOrder, NonPpf, Output

__all__ = ["AsWritten", "Barrier", "FirstOrder", "NonPpf", "Output"]
