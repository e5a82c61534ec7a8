"""The one result type every IK solver returns, and the input checks they share."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import IKError

__all__ = ["IKResult", "METHODS"]

#: The iterative methods of :func:`coursekit.ik.solve`.
METHODS = ("dls", "pinv", "transpose", "ccd", "fabrik")


@dataclass(slots=True)
class IKResult:
    """What an IK solver found.

    Attributes
    ----------
    angles : (n,) float
        Joint angles in radians (relative to the previous link / the joint's rest orientation).
    converged : bool
        True only when the end effector is within the tolerance of the target (``error <= tol``).
    iterations : int
        Iterations (sweeps for CCD, forward+backward passes for FABRIK) that were run.
    error : float
        Distance from the end effector to the target at ``angles`` (for position + orientation
        targets: the norm of the weighted 6-vector error). Never NaN.
    reason : str
        Why the solver stopped: ``"converged"``, ``"unreachable: ..."``, ``"stalled: ..."``,
        ``"max_iter ..."``, or how a converged result was reached.
    history : (k + 1, n) float or None
        With ``record=True``: the angles before the first and after each iteration.
    errors : (k + 1,) float or None
        With ``record=True``: the error matching each row of ``history``.
    positions : (3, d) float or None
        :func:`two_bone` only: root, elbow and end effector positions (d = 2 or 3).
    """

    angles: np.ndarray
    converged: bool
    iterations: int
    error: float
    reason: str
    history: np.ndarray | None = None
    errors: np.ndarray | None = None
    positions: np.ndarray | None = None

    def __repr__(self) -> str:
        a = np.array2string(np.asarray(self.angles), precision=4, suppress_small=True)
        return (
            f"IKResult(angles={a}, converged={self.converged}, iterations={self.iterations}, "
            f"error={self.error:.3g}, reason={self.reason!r})"
        )


def check_tol(tol) -> float:
    try:
        t = float(tol)
    except (TypeError, ValueError):
        raise IKError(f"tol: expected a positive number, got {tol!r}") from None
    if not t > 0 or not math.isfinite(t):
        raise IKError(f"tol: {tol!r} is not above 0; give a positive tolerance such as 1e-6")
    return t


def check_max_iter(max_iter) -> int:
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise IKError(f"max_iter: expected a positive integer, got {max_iter!r}")
    return int(max_iter)


def check_vector(x, size: int | tuple, name: str) -> np.ndarray:
    """A finite float vector of the given size (one of ``size`` when a tuple), else IKError naming it."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise IKError(f"{name}: cannot read {x!r} as numbers") from None
    sizes = size if isinstance(size, tuple) else (size,)
    if a.ndim != 1 or a.shape[0] not in sizes:
        want = " or ".join(f"({s},)" for s in sizes)
        raise IKError(f"{name}: expected shape {want}, got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        raise IKError(f"{name}: entry {int(np.flatnonzero(bad)[0])} is {a[bad][0]}; give finite numbers")
    return a


def check_limits(limits, n: int) -> np.ndarray | None:
    """``(n, 2)`` joint limits (min, max) in radians, or None; IKError naming a joint whose min > max."""
    if limits is None:
        return None
    try:
        lim = np.array(limits, dtype=np.float64)
    except (TypeError, ValueError):
        raise IKError(f"limits: cannot read {limits!r} as numbers") from None
    if lim.shape != (n, 2):
        raise IKError(f"limits: expected shape ({n}, 2), one (min, max) pair per joint, got {lim.shape}")
    if np.isnan(lim).any():
        j = int(np.argwhere(np.isnan(lim))[0, 0])
        raise IKError(f"limits: joint {j} has NaN; use -inf/inf for no limit")
    bad = lim[:, 0] > lim[:, 1]
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise IKError(
            f"limits: joint {j} has min {lim[j, 0]:.6g} above max {lim[j, 1]:.6g}; give (min, max) with min <= max"
        )
    lim.setflags(write=False)
    return lim


class StopRule:
    """When an iterative solver stops, shared by CCD and the Jacobian methods.

    Each iteration reports its error; the rule answers ``None`` (go on) or ``(converged, reason)``:
    within ``tol``; ``max_iter`` reached; or stalled, when the best error has improved by less than
    0.1 % over the last 25 iterations (a local minimum, a joint limit, an unreachable target), so a
    hopeless solve ends early with an honest reason instead of spinning to ``max_iter``.
    With ``record=True`` it also keeps the angles and error of every iteration (``hist``, ``errs``).
    """

    __slots__ = ("tol", "max_iter", "unit", "stall_hint", "hist", "errs", "check_at", "check_err", "best")

    def __init__(self, tol: float, max_iter: int, record: bool, unit: str = "iterations",
                 stall_hint: str = "a local minimum, a joint limit or a singularity"):
        self.tol = tol
        self.max_iter = max_iter
        self.unit = unit
        self.stall_hint = stall_hint
        self.hist = [] if record else None
        self.errs = [] if record else None
        self.check_at = 25
        self.check_err = self.best = math.inf

    def record(self, q, err: float) -> None:
        """Keep iteration's angles and error when recording."""
        if self.hist is not None:
            self.hist.append(list(q) if isinstance(q, list) else q.copy())
            self.errs.append(err)

    def __call__(self, q, it: int, err: float):
        self.record(q, err)
        if err <= self.tol:
            return True, "converged"
        if it >= self.max_iter:
            return False, f"max_iter: {self.max_iter} {self.unit} left the error at {err:.3g} > tol {self.tol:g}"
        if err < self.best:
            self.best = err
        if it == self.check_at:
            if self.best > 0.999 * self.check_err:
                return False, f"stalled: the error stays at {err:.3g} ({self.stall_hint})"
            self.check_at += 25
            self.check_err = self.best
        return None
