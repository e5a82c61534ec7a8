r"""Cyclic coordinate descent (CCD): one joint at a time, from the tip to the base, turn the joint so
that the end effector lies on the line from the joint to the target.

For joint i at :math:`p_i` with the end effector at :math:`p_e` and the target t, in the plane the
best turn is the signed angle between :math:`a = p_e - p_i` and :math:`b = t - p_i`:

.. math:: \Delta\theta_i = \operatorname{atan2}(a \times b,\ a \cdot b)

(about a 3D hinge axis :math:`\hat z`: the same with a and b projected onto the plane normal to
:math:`\hat z`, and :math:`a \times b` measured along :math:`\hat z`). The joints nearer the base do not
move, so one sweep needs the joint positions once and only rotates the end effector along.
One sweep is one iteration. Joint limits clamp each turn.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import IKError
from .chain import planar_points
from .result import StopRule, check_vector

__all__ = ["ccd_sweep"]

_atan2, _cos, _sin, _sqrt = math.atan2, math.cos, math.sin, math.sqrt


def ccd_sweep(lengths, angles, target, limits=None) -> np.ndarray:
    """One CCD sweep (tip to base) of a planar chain: the new relative angles ``(n,)``.

    Parameters
    ----------
    lengths : (n,) float
    angles : (n,) float
        Relative joint angles before the sweep, radians.
    target : (2,) float
    limits : (n, 2) float, optional

    Returns
    -------
    angles : (n,) float
        After turning joints n-1, n-2, ..., 0 once each.
    """
    L = tuple(float(v) for v in np.asarray(lengths, dtype=np.float64).reshape(-1))
    q = [float(v) for v in np.asarray(angles, dtype=np.float64).reshape(-1)]
    if len(q) != len(L):
        raise IKError(f"angles: expected {len(L)} angles, got {len(q)}")
    t = check_vector(target, 2, "target")
    lim = None if limits is None else [tuple(map(float, r)) for r in np.asarray(limits, dtype=np.float64)]
    q, *_ = planar_ccd(L, lim, float(t[0]), float(t[1]), q, 0.0, 1, False, force=1)
    return np.array(q)


def planar_ccd(L, lim, tx, ty, q, tol, max_iter, record, force=0):
    """Plain-Python CCD on a planar chain: (q, converged, iterations, error, reason, history, errors)."""
    n = len(L)
    stop = StopRule(tol, max_iter, record, "sweeps", "a joint limit or an unreachable target")
    it = 0
    while True:
        xs, ys = planar_points(L, q)
        x, y = xs[-1], ys[-1]
        err = _sqrt((tx - x) ** 2 + (ty - y) ** 2)
        if force:
            stop.record(q, err)
            if it >= force:
                return q, err <= tol, it, err, "one sweep", stop.hist, stop.errs
        else:
            verdict = stop(q, it, err)
            if verdict is not None:
                return q, verdict[0], it, err, verdict[1], stop.hist, stop.errs
        it += 1
        for i in range(n - 1, -1, -1):
            px = xs[i]
            py = ys[i]
            ax = x - px
            ay = y - py
            bx = tx - px
            by = ty - py
            d = _atan2(ax * by - ay * bx, ax * bx + ay * by)
            if lim is not None:
                lo, hi = lim[i]
                v = q[i] + d
                v = lo if v < lo else hi if v > hi else v
                d = v - q[i]
                q[i] = v
            else:
                q[i] += d
            c = _cos(d)
            s = _sin(d)
            x = px + c * ax - s * ay
            y = py + s * ax + c * ay


def hinge_angle(z, a, b) -> float:
    r"""Signed angle about unit axis z that turns a toward b (both projected onto the plane normal to z)."""
    a = a - (a @ z) * z
    b = b - (b @ z) * z
    return math.atan2(float(z @ np.cross(a, b)), float(a @ b))


def general_ccd(chain, p_t, q, tol, max_iter, record):
    """CCD on any revolute chain with ``frames()`` (position targets)."""
    q = np.array(q, dtype=np.float64)
    lim = chain.limits
    stop = StopRule(tol, max_iter, record, "sweeps", "a joint limit or an unreachable target")
    it = 0
    while True:
        p, z, _ = chain.frames(q)
        err = float(np.linalg.norm(p_t - p[-1]))
        verdict = stop(q, it, err)
        if verdict is not None:
            return q, verdict[0], it, err, verdict[1], stop.hist, stop.errs
        it += 1
        for i in range(chain.n - 1, -1, -1):
            if i < chain.n - 1:
                p, z, _ = chain.frames(q)
            d = hinge_angle(z[i], p[-1] - p[i], p_t - p[i])
            v = q[i] + d
            if lim is not None:
                v = min(max(v, lim[i, 0]), lim[i, 1])
            q[i] = v
