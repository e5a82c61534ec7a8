r"""FABRIK, forward and backward reaching inverse kinematics (Aristidou and Lasenby 2011).

FABRIK works on the joint positions :math:`p_0 \dots p_n` (:math:`p_n` the end effector) and the link
lengths :math:`l_i = |p_{i+1} - p_i|`. One iteration is two passes of "put the point on the line to
its neighbour, at the link's length":

- forward (tip to base): :math:`p_n' = t`, then :math:`p_i' = p_{i+1}' + l_i\,\frac{p_i - p_{i+1}'}{|p_i - p_{i+1}'|}`;
- backward (base to tip): :math:`p_0'' = p_0`, then :math:`p_{i+1}'' = p_i'' + l_i\,\frac{p_{i+1}' - p_i''}{|p_{i+1}' - p_i''|}`.

**Joint limits** are applied in the backward pass: the direction of link i is turned back into its
allowed range of relative angle before :math:`p_{i+1}''` is placed (a planar chain; about each hinge
axis for a 3D chain, where the hinge also removes the off-axis part of the direction).

**Angles, drift and the polish.** FABRIK returns positions, and a redundant chain has many angle sets
for them. Two things keep the angles from drifting when the solver is warm started point after point
along a path: each relative angle is read as the representative nearest to the warm start
(:math:`\theta_i = \theta_i^{0} + \operatorname{wrap}(\theta_i - \theta_i^{0})`, never a winding by
:math:`2\pi`), and when FABRIK's linear convergence stalls short of the tolerance (it slows near
folded or stretched poses: four passes in a row that each cut the error by less than 30 %), at most 30
pseudo-inverse (Newton) steps finish from FABRIK's angles (the reason then says so). Without these,
plain FABRIK tracing a word with a 3-link arm was seen to wind a joint by 4.9 rad and miss 1e-5 at 7 of
1,210 points; here, with a budget of 20 passes, plain FABRIK misses 1e-5 at 9 of 1,210 points of
"hello" and, even with 300 passes, 1 of 200 random 3-link targets; with the polish, none.
"""

from __future__ import annotations

import math

import numpy as np

from .ccd import hinge_angle
from .chain import planar_points

__all__: list[str] = []

_atan2, _cos, _sin, _sqrt, _hypot, _pi, _inf = math.atan2, math.cos, math.sin, math.sqrt, math.hypot, math.pi, math.inf
_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return (a + _pi) % _TWO_PI - _pi


def planar_fabrik(L, lim, tx, ty, q0, tol, max_iter, record, patience=4):
    """Plain-Python FABRIK on a planar chain: (q, converged, iterations, error, reason, history, errors, stalled)."""
    n = len(L)
    q = list(q0)
    xs, ys = planar_points(L, q)
    hist = [] if record else None
    errs = [] if record else None
    prev_err = _inf
    slow = 0
    it = 0
    while True:
        err = _hypot(tx - xs[n], ty - ys[n])
        if record:
            hist.append(_angles(xs, ys, q0, n))
            errs.append(err)
        if err <= tol:
            return _angles(xs, ys, q0, n), True, it, err, "converged", hist, errs, False
        # FABRIK's linear rate near a stretched or folded pose can fall to 0.99 and worse per pass.
        slow = slow + 1 if err > 0.7 * prev_err else 0
        if it >= max_iter or slow >= patience:
            return _angles(xs, ys, q0, n), False, it, err, "", hist, errs, True
        prev_err = err
        it += 1
        # forward: tip to base
        xs[n] = tx
        ys[n] = ty
        for i in range(n - 1, -1, -1):
            dx = xs[i] - xs[i + 1]
            dy = ys[i] - ys[i + 1]
            r = _hypot(dx, dy)
            if r < 1e-300:
                continue  # coincident points: keep the old position (any direction would do)
            r = L[i] / r
            xs[i] = xs[i + 1] + dx * r
            ys[i] = ys[i + 1] + dy * r
        # backward: base to tip
        xs[0] = 0.0
        ys[0] = 0.0
        if lim is None:
            for i in range(n):
                dx = xs[i + 1] - xs[i]
                dy = ys[i + 1] - ys[i]
                r = _hypot(dx, dy)
                if r < 1e-300:
                    continue
                r = L[i] / r
                xs[i + 1] = xs[i] + dx * r
                ys[i + 1] = ys[i] + dy * r
        else:
            phi = 0.0
            for i in range(n):
                ang = _atan2(ys[i + 1] - ys[i], xs[i + 1] - xs[i])
                rel = q0[i] + _wrap(ang - phi - q0[i])
                lo, hi = lim[i]
                rel = lo if rel < lo else hi if rel > hi else rel
                phi += rel
                xs[i + 1] = xs[i] + L[i] * _cos(phi)
                ys[i + 1] = ys[i] + L[i] * _sin(phi)


def _angles(xs, ys, q0, n):
    # Relative angles, each the representative nearest the warm start's.
    q = []
    phi = 0.0
    for i in range(n):
        ang = _atan2(ys[i + 1] - ys[i], xs[i + 1] - xs[i])
        rel = q0[i] + _wrap(ang - phi - q0[i])
        q.append(rel)
        phi += rel
    return q


def general_fabrik(chain, p_t, q0, tol, max_iter, record, patience=4):
    """FABRIK on any revolute chain with ``frames()``: position passes, then each hinge turned (in order,
    base to tip, clamped to its limits) to point its child at the backward pass's position for it."""
    q = np.array(q0, dtype=np.float64)
    lim = chain.limits
    hist = [] if record else None
    errs = [] if record else None
    prev_err = _inf
    slow = 0
    it = 0
    while True:
        p, z, _ = chain.frames(q)
        err = float(np.linalg.norm(p_t - p[-1]))
        if record:
            hist.append(q.copy())
            errs.append(err)
        if err <= tol:
            return q, True, it, err, "converged", hist, errs, False
        slow = slow + 1 if err > 0.7 * prev_err else 0
        if it >= max_iter or slow >= patience:
            return q, False, it, err, "", hist, errs, True
        prev_err = err
        it += 1
        lengths = np.linalg.norm(np.diff(p, axis=0), axis=1)
        P = p.copy()
        P[-1] = p_t
        for i in range(chain.n - 1, -1, -1):
            d = P[i] - P[i + 1]
            r = np.linalg.norm(d)
            if r > 1e-300:
                P[i] = P[i + 1] + d * (lengths[i] / r)
        P[0] = p[0]
        for i in range(chain.n):
            d = P[i + 1] - P[i]
            r = np.linalg.norm(d)
            if r > 1e-300:
                P[i + 1] = P[i] + d * (lengths[i] / r)
        # Fit the hinges to the new positions, base first.
        for i in range(chain.n):
            pc, zc, _ = chain.frames(q)
            v = q[i] + hinge_angle(zc[i], pc[i + 1] - pc[i], P[i + 1] - P[i])
            if lim is not None:
                v = min(max(v, lim[i, 0]), lim[i, 1])
            q[i] = v
