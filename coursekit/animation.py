r"""Keyframe controllers and interpolation: what drives both sprite and skeletal animation.

A **keyframe controller** walks along a timeline of keyframes with durations
:math:`d_0, \dots, d_{k-1}` (total :math:`T = \sum d_i`). After each ``update(dt)`` it reports
``current``, the index of the keyframe under the playhead, and ``param``, the normalized time within
that keyframe, :math:`u = (t - t_{current}) / d_{current} \in [0, 1]`, where :math:`t_i` is the
start of keyframe i. A sprite uses ``current`` as its cell index; a skeleton uses ``current`` and
``param`` to interpolate between key poses.

Exact time
----------
Adding a small float ``dt`` to a float time a million times drifts: every sum is rounded. The
controller keeps time as an integer number of ticks of :math:`2^{-64}` s (Python integers never
overflow). Every float of at least :math:`2^{-11}` s is a whole number of ticks, so sums of such
steps, and their reduction modulo the loop length, are exact: one ``update(1000.25 * T)`` lands on
exactly the same keyframe and param as a thousand small steps adding up to the same time.

Interpolation
-------------
- :func:`lerp`, :func:`slerp`: two influences (the keys on either side).
- :func:`catmull_rom`: four influences, :math:`p_{i-1}, p_i, p_{i+1}, p_{i+2}`; it passes through
  every key with tangent :math:`(p_{i+1} - p_{i-1})/2` there, so a loop of key poses moves smoothly
  through each one instead of turning sharply at the keys as lerp does.
- :func:`hermite` and :func:`bezier`: the same cubic written with end tangents or control points.

Value arrays are "points" whose **last axis holds the coordinates**: ``t`` is a float or an array
broadcast against the leading axes (for a scalar value pass shape-() arrays or floats). Key sequences
(:func:`sample_keys`) are ``(k, ...)`` with any trailing shape.
"""

from __future__ import annotations

import bisect
import math
import numbers
from fractions import Fraction

import numpy as np

from .errors import AnimationError
from .transforms import quat_slerp

__all__ = [
    "MODES",
    "KeyframeController",
    "keyframe_at",
    "lerp",
    "slerp",
    "catmull_rom",
    "catmull_rom_tangent",
    "hermite",
    "bezier",
    "catmull_rom_to_bezier",
    "sample_keys",
    "catmull_rom_loop",
]

MODES = ("loop", "pingpong", "clamp")
_K = 64  # ticks per second = 2**_K
_TICKS = 1 << _K


def _finite_real(x, name: str) -> float:
    if isinstance(x, (str, bytes, bool)):
        raise AnimationError(f"{name}: {x!r} is not a number of seconds")
    if not isinstance(x, numbers.Real):
        try:
            x = float(np.asarray(x).item())
        except Exception:
            raise AnimationError(f"{name}: {x!r} is not a number of seconds") from None
    x = float(x)
    if not math.isfinite(x):
        raise AnimationError(f"{name}: {x} is not finite; pass a finite number of seconds")
    return x


def _to_ticks(seconds: float) -> int:
    # ldexp is exact; round() of that float is the nearest whole tick (exact above 2**-11 s).
    return round(math.ldexp(seconds, _K))


class KeyframeController:
    r"""Plays a sequence of keyframes: ``update(dt)`` moves the playhead, ``current`` and ``param`` say where it is.

    Parameters
    ----------
    durations : sequence of float
        Seconds each keyframe lasts, all above 0; at least one.
    mode : {"loop", "pingpong", "clamp"}
        At the ends, ``loop`` wraps around (after the last keyframe comes the first), ``pingpong``
        turns back (0, 1, 2, 1, 0, 1, ...), ``clamp`` stops on the first or last keyframe.
    rate : float
        Playback speed: every ``update(dt)`` advances the timeline by ``rate * dt``. A negative rate
        (or a negative ``dt``) plays backwards; 0 pauses.

    Attributes
    ----------
    current : int
        Index of the keyframe under the playhead.
    param : float
        Normalized time within it, in [0, 1]: :math:`(t - t_{current}) / d_{current}`. It is measured
        along the timeline, so it decreases while a pingpong plays back.
    time : float
        Playhead position on the timeline, in [0, T] seconds.

    Notes
    -----
    A playhead exactly on the boundary between keyframes i and i+1 is in keyframe i+1 (param 0),
    except at the very end of the timeline (clamp, or the turning point of a pingpong), where it is in
    the last keyframe with param 1.

    Examples
    --------
    >>> c = KeyframeController([0.1, 0.1, 0.2], mode="pingpong")
    >>> [c.update(0.125).current for _ in range(6)]
    [1, 2, 2, 2, 1, 0]
    """

    def __init__(self, durations, mode: str = "loop", rate: float = 1.0):
        try:
            d = [float(x) for x in durations]
        except TypeError:
            raise AnimationError(f"durations: expected a sequence of seconds, got {durations!r}") from None
        except ValueError as e:
            raise AnimationError(f"durations: {e}") from None
        if not d:
            raise AnimationError("durations is empty: a controller needs at least one keyframe")
        for i, x in enumerate(d):
            if not (math.isfinite(x) and x > 0):
                raise AnimationError(f"keyframe {i}: duration {x} is not above 0 seconds; every keyframe must last a while")
        ticks = [_to_ticks(x) for x in d]
        if min(ticks) < 1:
            raise AnimationError(f"keyframe {ticks.index(min(ticks))}: duration is below 2**-64 s, too short to play")
        self._durations = tuple(d)
        self._dticks = ticks
        self._starts = [0]
        for t in ticks[:-1]:
            self._starts.append(self._starts[-1] + t)
        self._total = sum(ticks)
        self._phase = 0
        self._mode = "loop"
        self.mode = mode
        self.rate = rate

    @property
    def mode(self) -> str:
        """``"loop"``, ``"pingpong"`` or ``"clamp"``; changing it keeps the playhead where it is."""
        return self._mode

    @mode.setter
    def mode(self, value: str) -> None:
        if value not in MODES:
            raise AnimationError(f"mode: {value!r} is not one of {MODES}")
        pos = self._position()
        self._mode = value
        # at the very end a loop wraps to the start; everything else keeps the position
        self._phase = pos % self._total if value == "loop" else pos

    # ------------------------------------------------------------------ settings

    @property
    def rate(self) -> float:
        """Playback speed (negative plays backwards)."""
        return self._rate

    @rate.setter
    def rate(self, value) -> None:
        r = _finite_real(value, "rate")
        self._rate = r
        self._rate_ticks = Fraction(r) * _TICKS  # exact: floats are binary fractions

    @property
    def durations(self) -> tuple[float, ...]:
        """Seconds each keyframe lasts."""
        return self._durations

    @property
    def count(self) -> int:
        """Number of keyframes."""
        return len(self._durations)

    @property
    def total_duration(self) -> float:
        """T, the sum of the durations (seconds)."""
        return self._total / _TICKS

    # ------------------------------------------------------------------ playing

    def update(self, dt) -> "KeyframeController":
        """Advance the playhead by ``rate * dt`` seconds (negative plays backwards); returns self.

        Raises
        ------
        AnimationError
            If ``dt`` is NaN or infinite.
        """
        dt = _finite_real(dt, "dt")
        step = _to_ticks(dt) if self._rate == 1.0 else round(Fraction(dt) * self._rate_ticks)
        p = self._phase + step
        if self._mode == "loop":
            p %= self._total
        elif self._mode == "pingpong":
            p %= 2 * self._total
        else:
            p = min(max(p, 0), self._total)
        self._phase = p
        return self

    def seek(self, time) -> "KeyframeController":
        """Put the playhead at ``time`` seconds from the start (wrapped or clamped by the mode); returns self."""
        self._phase = 0
        saved, self._rate = self._rate, 1.0
        try:
            self.update(time)
        finally:
            self._rate = saved
        return self

    def seek_keyframe(self, index: int, param: float = 0.0) -> "KeyframeController":
        """Put the playhead in keyframe ``index`` at normalized time ``param`` (exactly, in ticks); returns self."""
        if isinstance(index, bool) or not isinstance(index, numbers.Integral) or not 0 <= index < self.count:
            raise AnimationError(f"keyframe index {index!r} is out of range 0..{self.count - 1}")
        u = _finite_real(param, "param")
        if not 0.0 <= u <= 1.0:
            raise AnimationError(f"param: {u} is not in [0, 1]")
        pos = self._starts[index] + round(Fraction(u) * self._dticks[index])
        self._phase = pos % self._total if self._mode == "loop" else pos
        return self

    def reset(self) -> "KeyframeController":
        """Back to the start of the first keyframe; returns self."""
        self._phase = 0
        return self

    def _position(self) -> int:
        p = self._phase
        return 2 * self._total - p if (self._mode == "pingpong" and p > self._total) else p

    @property
    def current(self) -> int:
        """Index of the keyframe under the playhead."""
        return min(bisect.bisect_right(self._starts, self._position()) - 1, self.count - 1)

    @property
    def param(self) -> float:
        """Normalized time within the current keyframe, in [0, 1]."""
        i = self.current
        return (self._position() - self._starts[i]) / self._dticks[i]

    @property
    def time(self) -> float:
        """Playhead position on the timeline, seconds in [0, T]."""
        return self._position() / _TICKS

    @property
    def direction(self) -> int:
        """+1 while the timeline plays forward, -1 while a pingpong plays back (times the sign of the rate)."""
        leg = -1 if (self._mode == "pingpong" and self._phase >= self._total) else 1
        return leg * (-1 if self._rate < 0 else 1)

    def __repr__(self) -> str:
        return (
            f"KeyframeController({self.count} keyframes, mode={self.mode!r}, rate={self._rate:g}, "
            f"current={self.current}, param={self.param:.4g})"
        )


def keyframe_at(durations, elapsed, mode: str = "loop") -> tuple[int, float]:
    """``(current, param)`` of a controller that has played ``elapsed`` seconds from the start.

    Parameters
    ----------
    durations : sequence of float
        Keyframe durations, all above 0.
    elapsed : float
        Seconds played (negative: played backwards from the start).
    mode : {"loop", "pingpong", "clamp"}

    Returns
    -------
    current : int
    param : float
    """
    c = KeyframeController(durations, mode).update(elapsed)
    return c.current, c.param


# --------------------------------------------------------------------------------------------------
# Interpolation
# --------------------------------------------------------------------------------------------------


def _values(*arrays):
    out = []
    for k, a in enumerate(arrays):
        a = np.asarray(a, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise AnimationError(f"value {k}: contains NaN or infinity")
        out.append(a)
    return out


def _param(t, like: np.ndarray) -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise AnimationError("t: contains NaN or infinity")
    return t[..., None] if like.ndim >= 1 else t


def lerp(a, b, t) -> np.ndarray:
    r"""Linear interpolation :math:`(1 - t)\,a + t\,b`.

    Parameters
    ----------
    a, b : (..., d) float or float
    t : float or (...) float
        0 gives a, 1 gives b; outside [0, 1] extrapolates.

    Returns
    -------
    p : (..., d) float
    """
    a, b = _values(a, b)
    t = _param(t, np.broadcast_to(a, np.broadcast_shapes(a.shape, b.shape)))
    return (1.0 - t) * a + t * b


def slerp(a, b, t) -> np.ndarray:
    r"""Spherical linear interpolation of unit quaternions; see :func:`coursekit.transforms.quat_slerp`.

    .. math:: \operatorname{slerp}(a, b, t) = \frac{\sin((1-t)\Omega)}{\sin\Omega}a + \frac{\sin(t\Omega)}{\sin\Omega}b

    Parameters
    ----------
    a, b : (..., 4) float
        Quaternions (w, x, y, z); the shorter arc is taken.
    t : float or (...) float

    Returns
    -------
    q : (..., 4) float
    """
    return quat_slerp(a, b, t)


# Uniform Catmull-Rom basis: p(t) = 1/2 [1 t t^2 t^3] M [p0 p1 p2 p3]^T
_CR = 0.5 * np.array([[0.0, 2.0, 0.0, 0.0], [-1.0, 0.0, 1.0, 0.0], [2.0, -5.0, 4.0, -1.0], [-1.0, 3.0, -3.0, 1.0]])


def _cr_weights(t: np.ndarray, derivative: bool = False) -> np.ndarray:
    if derivative:
        powers = np.stack([np.zeros_like(t), np.ones_like(t), 2 * t, 3 * t * t], axis=-1)
    else:
        powers = np.stack([np.ones_like(t), t, t * t, t * t * t], axis=-1)
    return powers @ _CR  # (..., 4): the weight of each of the four influences


def catmull_rom(p0, p1, p2, p3, t) -> np.ndarray:
    r"""Uniform Catmull-Rom spline segment from ``p1`` (t = 0) to ``p2`` (t = 1).

    .. math:: p(t) = \tfrac12\left(2p_1 + (p_2 - p_0)\,t + (2p_0 - 5p_1 + 4p_2 - p_3)\,t^2
              + (-p_0 + 3p_1 - 3p_2 + p_3)\,t^3\right)

    Four influences: the two keys the segment joins and one on either side. It passes through
    :math:`p_1` and :math:`p_2` with tangents :math:`p'(0) = (p_2 - p_0)/2`,
    :math:`p'(1) = (p_3 - p_1)/2`.

    Parameters
    ----------
    p0, p1, p2, p3 : (..., d) float or float
    t : float or (...) float

    Returns
    -------
    p : (..., d) float
    """
    p0, p1, p2, p3 = _values(p0, p1, p2, p3)
    like = np.broadcast_to(p0, np.broadcast_shapes(p0.shape, p1.shape, p2.shape, p3.shape))
    w = _cr_weights(_param(t, like))
    return w[..., 0] * p0 + w[..., 1] * p1 + w[..., 2] * p2 + w[..., 3] * p3


def catmull_rom_tangent(p0, p1, p2, p3, t) -> np.ndarray:
    r"""Derivative :math:`dp/dt` of :func:`catmull_rom` (per unit of t).

    Returns
    -------
    dp : (..., d) float
    """
    p0, p1, p2, p3 = _values(p0, p1, p2, p3)
    like = np.broadcast_to(p0, np.broadcast_shapes(p0.shape, p1.shape, p2.shape, p3.shape))
    w = _cr_weights(_param(t, like), derivative=True)
    return w[..., 0] * p0 + w[..., 1] * p1 + w[..., 2] * p2 + w[..., 3] * p3


def hermite(p0, m0, p1, m1, t) -> np.ndarray:
    r"""Cubic Hermite segment from ``p0`` with tangent ``m0`` to ``p1`` with tangent ``m1``.

    .. math:: p(t) = (2t^3 - 3t^2 + 1)\,p_0 + (t^3 - 2t^2 + t)\,m_0 + (-2t^3 + 3t^2)\,p_1 + (t^3 - t^2)\,m_1

    Catmull-Rom is the Hermite curve with :math:`m_i = (p_{i+1} - p_{i-1})/2`.

    Returns
    -------
    p : (..., d) float
    """
    p0, m0, p1, m1 = _values(p0, m0, p1, m1)
    t = _param(t, np.broadcast_to(p0, np.broadcast_shapes(p0.shape, p1.shape)))
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * m1


def bezier(p0, p1, p2, p3, t) -> np.ndarray:
    r"""Cubic Bezier curve with control points ``p0..p3`` (passes through p0 and p3 only).

    .. math:: p(t) = (1-t)^3 p_0 + 3(1-t)^2 t\,p_1 + 3(1-t)t^2 p_2 + t^3 p_3

    Returns
    -------
    p : (..., d) float
    """
    p0, p1, p2, p3 = _values(p0, p1, p2, p3)
    t = _param(t, np.broadcast_to(p0, np.broadcast_shapes(p0.shape, p3.shape)))
    s = 1.0 - t
    return s**3 * p0 + 3 * s * s * t * p1 + 3 * s * t * t * p2 + t**3 * p3


def catmull_rom_to_bezier(p0, p1, p2, p3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Bezier control points of the Catmull-Rom segment from p1 to p2.

    .. math:: b_0 = p_1,\quad b_1 = p_1 + \tfrac{p_2 - p_0}{6},\quad b_2 = p_2 - \tfrac{p_3 - p_1}{6},\quad b_3 = p_2

    Returns
    -------
    b0, b1, b2, b3 : (..., d) float
    """
    p0, p1, p2, p3 = _values(p0, p1, p2, p3)
    return p1.copy(), p1 + (p2 - p0) / 6.0, p2 - (p3 - p1) / 6.0, p2.copy()


_METHODS = ("catmull-rom", "linear", "step")


def sample_keys(keys, s, method: str = "catmull-rom", loop: bool = True) -> np.ndarray:
    r"""Interpolate a sequence of keys at key-parameter ``s`` (key i sits at s = i).

    Segment :math:`i = \lfloor s \rfloor`, local :math:`t = s - i`; ``"catmull-rom"`` uses keys
    :math:`i-1, i, i+1, i+2`, ``"linear"`` keys i and i+1, ``"step"`` key i. With ``loop=True`` the
    key indices wrap modulo k (the segment from the last key back to the first exists, and
    :math:`s` is read modulo k), so a cycle of key poses has no seam. With ``loop=False`` ``s`` is
    clamped to [0, k-1] and the end keys are repeated as their own outer neighbours.

    Parameters
    ----------
    keys : (k, ...) float
        k >= 1 key values of any trailing shape (key poses, points, angles).
    s : float or (m...) float
        Where to sample. A keyframe controller over the keys gives ``s = current + param``.
    method : {"catmull-rom", "linear", "step"}
    loop : bool

    Returns
    -------
    values : (m..., ...) float
    """
    k_arr = np.asarray(keys, dtype=np.float64)
    if k_arr.ndim < 1 or k_arr.shape[0] < 1:
        raise AnimationError(f"keys: expected a (k, ...) array with at least one key, got shape {k_arr.shape}")
    if not np.all(np.isfinite(k_arr)):
        raise AnimationError("keys: contain NaN or infinity")
    if method not in _METHODS:
        raise AnimationError(f"method: {method!r} is not one of {_METHODS}")
    s = np.asarray(s, dtype=np.float64)
    if not np.all(np.isfinite(s)):
        raise AnimationError("s: contains NaN or infinity")
    k = k_arr.shape[0]
    if loop:
        s = np.mod(s, k)
        i = np.floor(s).astype(np.int64)
        i = np.minimum(i, k - 1)  # np.mod may round up to k for tiny negative s
        t = s - i
        idx = lambda j: np.mod(i + j, k)  # noqa: E731
    else:
        s = np.clip(s, 0.0, k - 1)
        i = np.minimum(np.floor(s).astype(np.int64), max(k - 2, 0))
        t = s - i
        idx = lambda j: np.clip(i + j, 0, k - 1)  # noqa: E731
    tt = t.reshape(t.shape + (1,) * (k_arr.ndim - 1))
    if method == "step":
        return k_arr[idx(0)].copy()
    if method == "linear":
        a, b = k_arr[idx(0)], k_arr[idx(1)]
        return (1.0 - tt) * a + tt * b
    w = _cr_weights(tt)
    return (
        w[..., 0] * k_arr[idx(-1)] + w[..., 1] * k_arr[idx(0)] + w[..., 2] * k_arr[idx(1)] + w[..., 3] * k_arr[idx(2)]
    )


def catmull_rom_loop(keys, s) -> np.ndarray:
    """Catmull-Rom through a closed loop of keys: ``sample_keys(keys, s, "catmull-rom", loop=True)``."""
    return sample_keys(keys, s, "catmull-rom", loop=True)
