r"""One entry point for every iterative IK method: :func:`solve`.

The slides' IK step: *determine local poses such that FK yields the end effector's world transform*.
``solve`` returns the local poses as joint angles in an :class:`IKResult` whose ``converged`` is true
only when forward kinematics of those angles puts the end effector within ``tol`` of the target.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import IKError
from .ccd import general_ccd, planar_ccd
from .chain import PlanarChain
from .fabrik import general_fabrik, planar_fabrik
from .jacobian_methods import general_jacobian_solve, planar_jacobian_solve
from .result import METHODS, IKResult, check_max_iter, check_tol, check_vector

__all__ = ["solve", "default_initial", "MAX_ITER"]

#: Default iteration budgets (sweeps for CCD, passes for FABRIK).
MAX_ITER = {"dls": 200, "pinv": 200, "transpose": 2000, "ccd": 2000, "fabrik": 300}

#: FABRIK's polish: at most this many pseudo-inverse steps after FABRIK stalls.
POLISH_STEPS = 30


def default_initial(chain) -> np.ndarray:
    """The start used when ``initial`` is None: every joint bent by 0.1 rad (clamped to the limits).

    Not the straight arm: there the Jacobian's columns are parallel (a singularity) and the
    transpose method cannot move toward targets along the arm.
    """
    q = np.full(chain.n, 0.1)
    return chain.clamp(q) if chain.limits is not None else q


def _start(chain) -> list:
    q = getattr(chain, "_default_start", None)
    if q is None:
        q = default_initial(chain).tolist()
        try:
            chain._default_start = q
        except AttributeError:
            return list(q)
    return list(q)


def _planar_target(target):
    # Fast path for the common case, a length-2 sequence of finite floats.
    try:
        if len(target) == 2:
            tx, ty = float(target[0]), float(target[1])
            if math.isfinite(tx) and math.isfinite(ty):
                return tx, ty, None
    except (TypeError, ValueError):
        pass
    t = check_vector(target, (2, 3), "target")
    return float(t[0]), float(t[1]), (float(t[2]) if t.size == 3 else None)


def solve(chain, target, method: str = "dls", initial=None, tol: float = 1e-6, max_iter: int | None = None,
          max_step: float = 0.5, record: bool = False, rcond: float = 1e-4, epsilon: float | None = None,
          damping: float | None = None, orientation_weight: float = 1.0, polish: bool = True) -> IKResult:
    r"""Joint angles that put the chain's end effector on the target.

    Parameters
    ----------
    chain : PlanarChain or RevoluteChain or DHChain
    target : array_like
        Planar chain: ``(x, y)``, or ``(x, y, phi)`` with the last link's world angle phi (Jacobian
        methods only). 3D chain: a position ``(3,)`` or a 4x4 world transform (position and
        orientation; Jacobian methods only).
    method : {"dls", "pinv", "transpose", "ccd", "fabrik"}
    initial : (n,) float, optional
        Warm start (the previous frame's solution, say). Default :func:`default_initial`.
    tol : float
        > 0; ``converged`` means ``error <= tol``.
    max_iter : int, optional
        Iteration budget; default :data:`MAX_ITER` of the method.
    max_step : float
        Largest change of any joint angle in one Jacobian step, radians.
    record : bool
        Keep every iterate in ``result.history`` and ``result.errors``.
    rcond : float
        pinv: singular values below ``rcond * sigma_max`` are dropped.
    epsilon, damping : float, optional
        dls: the singular value below which damping starts, and the largest damping
        :math:`\lambda_{max}`; default 0.02 and 0.05 times the chain's reach.
    orientation_weight : float
        Length that one radian of orientation error counts as (position + orientation targets).
    polish : bool
        FABRIK: finish with at most 30 pseudo-inverse (Newton) steps when FABRIK stalls short of ``tol``.

    Returns
    -------
    IKResult
        ``reason`` says ``"converged"``, or why not: ``"unreachable: ..."`` (the best pose is still
        returned), ``"stalled: ..."``, ``"max_iter: ..."``.

    Raises
    ------
    IKError
        For a NaN target, a target of the wrong shape, an unknown method, ``tol <= 0``, an initial
        guess of the wrong length.
    """
    if method not in METHODS:
        raise IKError(f"method: unknown method {method!r}; use one of {', '.join(METHODS)}")
    if not (isinstance(tol, float) and tol > 0.0):
        tol = check_tol(tol)
    if max_iter is None:
        max_iter = MAX_ITER[method]
    else:
        max_iter = check_max_iter(max_iter)
    n = chain.n
    if initial is None:
        q = _start(chain)
    else:
        q = None
        if chain.limits is None and type(initial) in (list, tuple, np.ndarray) and len(initial) == n:
            # fast path for warm starts: plain finite numbers
            q = [float(v) for v in initial]
            if not all(map(math.isfinite, q)):
                q = None
        if q is None:
            q0 = check_vector(initial, n, "initial")
            q = (chain.clamp(q0) if chain.limits is not None else q0).tolist()
    reach = chain.reach
    eps = 0.02 * reach if epsilon is None else float(epsilon)
    lam = 0.05 * reach if damping is None else float(damping)

    if isinstance(chain, PlanarChain):
        tx, ty, phi = _planar_target(target)
        d = math.hypot(tx, ty)
        unreachable = not (chain.inner_reach - tol <= d <= reach + tol)
        if phi is None:
            lim = chain._lim
            L = chain._L
            if method == "ccd":
                out = planar_ccd(L, lim, tx, ty, q, tol, max_iter, record)
            elif method == "fabrik":
                out = planar_fabrik(L, lim, tx, ty, q, tol, max_iter, record, 4 if polish else max_iter + 1)
                if out[7]:
                    out = _polish(out, polish, lambda q1, k, rec: planar_jacobian_solve(
                        L, lim, tx, ty, list(q1), "pinv", tol, k, max_step, rec, rcond, eps, lam), record)
            else:
                out = planar_jacobian_solve(L, lim, tx, ty, q, method, tol, max_iter, max_step, record, rcond, eps, lam)
            return _result(out, unreachable, lambda: f"the target is {d:.6g} from the base, outside the reach "
                           f"[{chain.inner_reach:.6g}, {reach:.6g}]", record)
        if method in ("ccd", "fabrik"):
            raise IKError(f"method {method!r} takes position targets (x, y); use a Jacobian method "
                          "(dls, pinv, transpose) for a target with an orientation")
        R_t = np.array([[math.cos(phi), -math.sin(phi), 0.0], [math.sin(phi), math.cos(phi), 0.0], [0.0, 0.0, 1.0]])
        out = general_jacobian_solve(chain, np.array([tx, ty, 0.0]), R_t, method, q, tol, max_iter, max_step,
                                     record, rcond, eps, lam, orientation_weight)
        return _result(out, unreachable, lambda: f"the target is {d:.6g} from the base, outside the reach "
                       f"[{chain.inner_reach:.6g}, {reach:.6g}]", record)

    # General 3D chains.
    try:
        T = np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError):
        raise IKError(f"target: cannot read {target!r} as numbers") from None
    if T.shape == (4, 4):
        if not np.all(np.isfinite(T)):
            raise IKError("target: the 4x4 transform contains NaN or infinity")
        p_t, R_t = T[:3, 3].copy(), T[:3, :3].copy()
        if not np.allclose(R_t.T @ R_t, np.eye(3), atol=1e-6):
            raise IKError("target: the 4x4 transform's 3x3 block is not a rotation (it has scale or shear)")
    else:
        p_t, R_t = check_vector(T, 3, "target"), None
    base = chain.frames(np.zeros(n))[0][0]
    d = float(np.linalg.norm(p_t - base))
    unreachable = d > reach + tol
    if R_t is not None and method in ("ccd", "fabrik"):
        raise IKError(f"method {method!r} takes position targets; use dls, pinv or transpose for a 4x4 target")
    if method == "ccd":
        out = general_ccd(chain, p_t, q, tol, max_iter, record)
    elif method == "fabrik":
        out = general_fabrik(chain, p_t, q, tol, max_iter, record, 4 if polish else max_iter + 1)
        if out[7]:
            out = _polish(out, polish, lambda q1, k, rec: general_jacobian_solve(
                chain, p_t, None, "pinv", q1, tol, k, max_step, rec, rcond, eps, lam, orientation_weight), record)
    else:
        out = general_jacobian_solve(chain, p_t, R_t, method, q, tol, max_iter, max_step, record, rcond, eps, lam,
                                     orientation_weight)
    return _result(out, unreachable, lambda: f"the target is {d:.6g} from the first joint, beyond the reach {reach:.6g}",
                   record)


def _polish(out, polish, run, record):
    q, ok, it, err, _, hist, errs, _stalled = out
    if not polish:
        return q, ok, it, err, f"max_iter: {it} FABRIK passes left the error at {err:.3g} (polish=False)", hist, errs
    q2, ok2, k, err2, why2, hist2, errs2 = run(q, POLISH_STEPS, record)
    if record:
        hist = hist + hist2[1:]
        errs = errs + errs2[1:]
    if ok2:
        why = f"converged (after {it} FABRIK passes, {k} pseudo-inverse steps)"
    else:
        why = f"{why2} (after {it} FABRIK passes and a pseudo-inverse polish)"
    return q2, ok2, it + k, err2, why, hist, errs


def _result(out, unreachable, where, record):
    q, ok, it, err, why, hist, errs = out[:7]
    if unreachable:
        ok = False
        why = f"unreachable: {where()}; returning the closest pose found ({why})"
    if hist is None:
        return IKResult(np.array(q, dtype=np.float64), ok, it, err, why)
    return IKResult(np.array(q, dtype=np.float64), bool(ok), int(it), float(err), why,
                    np.array(hist, dtype=np.float64), np.array(errs, dtype=np.float64))
