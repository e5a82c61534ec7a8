r"""Batched rotations and rigid transforms: quaternions, dual quaternions and 4x4 matrices.

This is the fast path that the rest of coursekit calls. Every function is batched over leading axes:
quaternions are ``(..., 4)``, dual quaternions ``(..., 8)``, matrices ``(..., 4, 4)`` or
``(..., 3, 3)``, points ``(..., 3)``.

Conventions
-----------
- Column vectors, :math:`v' = M v`; 4x4 homogeneous float64 matrices.
- Quaternions are scalar first, :math:`q = (w, x, y, z)`, Hamilton product, active rotations:
  :math:`v' = q\,v\,q^*`.
- A local transform is :math:`M = T\,R\,S`: scale first, then rotate, then translate.
- Dual quaternions are 8 floats, the real part :math:`q` then the dual part :math:`r`, each
  :math:`(w, x, y, z)`, with :math:`r = \tfrac12 t\,q` for the translation :math:`t` as a pure
  quaternion, as on the slides; back with :math:`t = 2\,r\,q^*`.

Layering: this module sits *below* :mod:`coursekit.numbers`. The teaching types ``Quaternion`` and
``DualQuaternion`` are faces over these functions (one Shepperd's method, one slerp, one axis-angle,
one rigidity check); nothing here imports them.

Where this sits among coursekit's layers, and the conventions it keeps: ARCHITECTURE.md in the repository.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .errors import DualQuaternionError, MatrixError, QuaternionError, ShapeError

__all__ = [
    "quat_identity",
    "quat_normalize",
    "quat_from_axis_angle",
    "quat_to_axis_angle",
    "quat_from_euler",
    "quat_multiply",
    "quat_conjugate",
    "quat_inverse",
    "quat_rotate",
    "quat_to_matrix",
    "quat_from_matrix",
    "quat_angle",
    "quat_slerp",
    "quat_nlerp",
    "trs_to_matrix",
    "matrix_to_trs",
    "rigid_inverse",
    "transform_points",
    "is_rigid",
    "dq_identity",
    "dq_from_rotation_translation",
    "dq_to_rotation_translation",
    "dq_from_matrix",
    "dq_to_matrix",
    "dq_multiply",
    "dq_conjugate",
    "dq_quaternion_conjugate",
    "dq_dual_conjugate",
    "dq_combined_conjugate",
    "dq_normalize",
    "dq_transform_points",
    "dq_is_unit",
    "ScrewParameters",
    "dq_screw_parameters",
    "dq_from_screw_parameters",
    "dq_power",
    "dq_sclerp",
]

_EPS = 1e-12

#: Default tolerance of the rigidity contract (:func:`is_rigid`, :func:`dq_from_matrix`): the largest
#: :math:`|R^T R - I|` accepted. Real characters' skinning matrices, from float32 files and composed
#: through their hierarchies, reach about 1e-5; a scale or shear that matters is far above 1e-4.
RIGID_ATOL = 1e-4

#: Below this length of a unit quaternion's vector part it is the identity (w = +-1): no axis.
_AXIS_EPS = 1e-15


def _array(x: ArrayLike, name: str, last: tuple[int, ...]) -> np.ndarray:
    """Return ``x`` as a float64 array whose trailing shape is ``last``, finite everywhere."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim < len(last) or a.shape[a.ndim - len(last):] != last:
        want = "(..., " + ", ".join(str(d) for d in last) + ")"
        raise ShapeError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ShapeError(f"{name}: contains NaN or infinity at index {tuple(int(i) for i in bad)}")
    return a


def _at_index(mask: np.ndarray) -> str:
    """`` at index (i, j)`` of the first True entry of ``mask``; nothing for a single item (a 0-d mask)."""
    idx = np.argwhere(mask)[0]
    return f" at index {tuple(int(i) for i in idx)}" if idx.size else ""


# --------------------------------------------------------------------------------------------------
# Quaternions
# --------------------------------------------------------------------------------------------------


def quat_identity(shape: tuple[int, ...] | int = ()) -> np.ndarray:
    """Identity quaternions ``(1, 0, 0, 0)``.

    Parameters
    ----------
    shape : int or tuple of int
        Leading shape of the batch.

    Returns
    -------
    q : (*shape, 4) float
    """
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    q = np.zeros(shape + (4,))
    q[..., 0] = 1.0
    return q


def quat_normalize(q: ArrayLike, name: str = "q") -> np.ndarray:
    r"""Unit quaternions :math:`q / \lVert q \rVert`.

    Parameters
    ----------
    q : (..., 4) float
        Quaternions ``(w, x, y, z)``; none may be zero or NaN.
    name : str
        Used in error messages.

    Returns
    -------
    q : (..., 4) float
        Unit quaternions.

    Raises
    ------
    QuaternionError
        If a quaternion has zero length (it encodes no rotation), naming its index.
    ShapeError
        If the shape is not ``(..., 4)`` or a component is NaN.
    """
    try:
        q = _array(q, name, (4,))
    except ShapeError as e:
        raise QuaternionError(str(e) + " (a rotation needs 4 finite numbers w, x, y, z)") from None
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    zero = n[..., 0] < _EPS
    if np.any(zero):
        raise QuaternionError(
            f"{name}: quaternion{_at_index(zero)} has zero length and encodes no rotation "
            "(use (1, 0, 0, 0) for 'no rotation')"
        )
    return q / n


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> np.ndarray:
    r"""Quaternions rotating by ``angle`` radians about ``axis``.

    .. math:: q = \left(\cos\tfrac{\theta}{2},\ \hat n \sin\tfrac{\theta}{2}\right)

    Parameters
    ----------
    axis : (..., 3) float
        Rotation axes; normalized here, must not be zero.
    angle : (...) float
        Angles in radians, right-handed about the axis.

    Returns
    -------
    q : (..., 4) float
        Unit quaternions, batched over the broadcast of ``axis`` and ``angle``.
    """
    axis = _array(axis, "axis", (3,))
    angle = np.asarray(angle, dtype=np.float64)
    if not np.all(np.isfinite(angle)):
        raise ShapeError("angle: contains NaN or infinity")
    n = np.linalg.norm(axis, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise QuaternionError(f"axis: zero-length axis{_at_index(n[..., 0] < _EPS)}; give a direction")
    unit = axis / n
    half = 0.5 * angle[..., None]
    xyz = unit * np.sin(half)
    w = np.broadcast_to(np.cos(half), xyz.shape[:-1] + (1,))
    return np.concatenate([w, xyz], axis=-1)


def quat_to_axis_angle(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    r"""Axis and angle of unit quaternions, :math:`\theta = 2\operatorname{atan2}(|\vec v|, w)`, :math:`\hat n = \vec v/|\vec v|`.

    The slides' :math:`\theta = 2\arccos w` is the same in exact arithmetic, but it loses the digits of
    small angles: :math:`\cos` is flat near 0, so :math:`w = \cos(\theta/2) \approx 1 - \theta^2/8`
    rounds to 1 for tiny :math:`\theta`, and :math:`\arccos` is steep near 1 (its slope goes to
    infinity), so the rounding error in :math:`w` becomes a large error in :math:`\theta`. ``atan2``
    reads the angle from the vector part too, which keeps those digits, and is accurate everywhere.

    Parameters
    ----------
    q : (..., 4) float
        Normalized here; none may be zero.

    Returns
    -------
    axis : (..., 3) float
        Unit axes; ``(1, 0, 0)`` for the identity (:math:`|\vec v| < 10^{-15}`, any axis would do).
    angle : (...) float
        Angles in ``[0, 2 pi)`` radians; 0 for the identity (:math:`w = \pm 1`, :math:`\vec v = 0`).
    """
    q = quat_normalize(q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    has_axis = s >= _AXIS_EPS
    angle = np.where(has_axis, 2.0 * np.arctan2(s, q[..., 0]), 0.0)
    axis = np.where(has_axis[..., None], v / np.where(has_axis, s, 1.0)[..., None], np.array([1.0, 0.0, 0.0]))
    return axis, angle


_AXES = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}


def quat_from_euler(angles: ArrayLike, order: str = "xyz") -> np.ndarray:
    r"""Quaternions from three Euler angles.

    The convention is scipy's: a lower-case ``order`` is *extrinsic* (rotate about the fixed axes
    in that order), upper case is *intrinsic* (about the moving axes). For ``order="xyz"``,

    .. math:: q = q_z(\gamma)\, q_y(\beta)\, q_x(\alpha), \qquad R = R_z R_y R_x

    so the x rotation is applied first.

    Parameters
    ----------
    angles : (..., 3) float
        Angles in radians, one for each letter of ``order``.
    order : str
        Three letters from ``xyz`` (all lower or all upper case), e.g. ``"xyz"``, ``"zyx"``, ``"XYZ"``.

    Returns
    -------
    q : (..., 4) float
    """
    angles = _array(angles, "angles", (3,))
    if (
        not isinstance(order, str)
        or len(order) != 3
        or not (order.islower() or order.isupper())
        or any(c not in "xyz" for c in order.lower())
    ):
        raise ShapeError(f"order: {order!r} is not three of 'xyz' in one case (e.g. 'xyz' extrinsic or 'XYZ' intrinsic)")
    qs = [quat_from_axis_angle(_AXES[c], angles[..., i]) for i, c in enumerate(order.lower())]
    if order.islower():  # extrinsic: later rotations multiply on the left
        return quat_multiply(qs[2], quat_multiply(qs[1], qs[0]))
    return quat_multiply(qs[0], quat_multiply(qs[1], qs[2]))


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    r"""Hamilton products :math:`a\,b` (apply ``b`` first, then ``a``).

    .. math:: ab = (a_w b_w - \vec a\cdot\vec b,\ a_w\vec b + b_w\vec a + \vec a\times\vec b)

    Parameters
    ----------
    a, b : (..., 4) float
        Broadcast against each other.

    Returns
    -------
    ab : (..., 4) float
    """
    a = _array(a, "a", (4,))
    b = _array(b, "b", (4,))
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    r"""Conjugates :math:`q^* = (w, -x, -y, -z)`; the inverse rotation for unit quaternions.

    Parameters
    ----------
    q : (..., 4) float

    Returns
    -------
    q_conj : (..., 4) float
    """
    q = _array(q, "q", (4,))
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_inverse(q: ArrayLike) -> np.ndarray:
    r"""Inverses :math:`q^{-1} = q^* / \lVert q\rVert^2`.

    Parameters
    ----------
    q : (..., 4) float
        Nonzero quaternions.

    Returns
    -------
    q_inv : (..., 4) float
    """
    q = _array(q, "q", (4,))
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    if np.any(n2 < _EPS**2):
        raise QuaternionError(f"q: quaternion{_at_index(n2[..., 0] < _EPS**2)} is zero and has no inverse")
    return quat_conjugate(q) / n2


def quat_rotate(q: ArrayLike, v: ArrayLike) -> np.ndarray:
    r"""Rotate vectors by unit quaternions, :math:`v' = q\,v\,q^*`.

    Uses the expansion :math:`v' = v + 2w(\vec u\times v) + 2\vec u\times(\vec u\times v)` with
    :math:`q = (w, \vec u)`, which is cheaper than two Hamilton products.

    Parameters
    ----------
    q : (..., 4) float
        Unit quaternions (normalized here).
    v : (..., 3) float
        Vectors, broadcast against ``q``.

    Returns
    -------
    v_rot : (..., 3) float
    """
    q = quat_normalize(q)
    v = _array(v, "v", (3,))
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_to_matrix(q: ArrayLike) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    q : (..., 4) float
        Quaternions ``(w, x, y, z)``; normalized here.

    Returns
    -------
    R : (..., 3, 3) float
        Proper rotation matrices acting on column vectors.
    """
    q = quat_normalize(q)
    w, x, y, z = np.moveaxis(q, -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.stack(
        [
            1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
        ],
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(m: ArrayLike) -> np.ndarray:
    r"""Unit quaternions of rotation matrices, robust for every angle including 180 degrees.

    Shepperd's method: of the four candidates :math:`4w^2 = 1 + \operatorname{tr}R`,
    :math:`4x^2 = 1 + R_{00} - R_{11} - R_{22}`, ..., take the largest, so the division is never by a
    small number. The result has :math:`w \ge 0`.

    Parameters
    ----------
    m : (..., 3, 3) or (..., 4, 4) float
        Rotation matrices (the upper-left 3x3 block of a 4x4 is used). They should be orthonormal
        with determinant +1; small deviations are absorbed.

    Returns
    -------
    q : (..., 4) float
    """
    m = np.asarray(m, dtype=np.float64)
    if m.ndim >= 2 and m.shape[-2:] == (4, 4):
        m = m[..., :3, :3]
    m = _array(m, "m", (3, 3))
    r00, r11, r22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = np.stack([1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22], axis=-1)
    k = np.argmax(cand, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], axis=-1)[..., 0], _EPS))
    d21 = m[..., 2, 1] - m[..., 1, 2]
    d02 = m[..., 0, 2] - m[..., 2, 0]
    d10 = m[..., 1, 0] - m[..., 0, 1]
    s21 = m[..., 2, 1] + m[..., 1, 2]
    s02 = m[..., 0, 2] + m[..., 2, 0]
    s10 = m[..., 1, 0] + m[..., 0, 1]
    q0 = np.stack([s / 4, d21 / s, d02 / s, d10 / s], axis=-1)
    q1 = np.stack([d21 / s, s / 4, s10 / s, s02 / s], axis=-1)
    q2 = np.stack([d02 / s, s10 / s, s / 4, s21 / s], axis=-1)
    q3 = np.stack([d10 / s, s02 / s, s21 / s, s / 4], axis=-1)
    q = np.choose(k[..., None], [q0, q1, q2, q3])
    q = np.where(q[..., :1] < 0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_angle(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    r"""Rotation angle between unit quaternions, :math:`2\arccos|a\cdot b|` in ``[0, pi]`` radians.

    Parameters
    ----------
    a, b : (..., 4) float

    Returns
    -------
    angle : (...) float
    """
    a = quat_normalize(a, "a")
    b = quat_normalize(b, "b")
    d = np.abs(np.sum(a * b, axis=-1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def _interpolation_keys(a: ArrayLike, b: ArrayLike, t: ArrayLike,
                        shortest: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unit keys, ``t`` with a trailing axis, and ``a . b``; with ``shortest``, ``b`` on ``a``'s side (a tie keeps ``b``)."""
    a = quat_normalize(a, "a")
    b = quat_normalize(b, "b")
    t_ = np.asarray(t, dtype=np.float64)[..., None]
    if not np.all(np.isfinite(t_)):
        raise ShapeError("t: contains NaN or infinity")
    d = np.sum(a * b, axis=-1, keepdims=True)
    if shortest:
        b = np.where(d < 0, -b, b)
        d = np.abs(d)
    return a, b, t_, d


def quat_slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike, shortest: bool = True) -> np.ndarray:
    r"""Spherical linear interpolation, constant angular speed from ``a`` (t=0) to ``b`` (t=1).

    .. math:: \operatorname{slerp}(a, b, t) = \frac{\sin((1-t)\Omega)}{\sin\Omega}a + \frac{\sin(t\Omega)}{\sin\Omega}b,
              \qquad \cos\Omega = a\cdot b

    With ``shortest=True`` (the default) ``b`` is negated when :math:`a\cdot b < 0`, since ``b`` and
    ``-b`` are the same rotation and the path through ``-b`` is the shorter one. Near
    :math:`\Omega = 0` it falls back to a normalized lerp.

    Parameters
    ----------
    a, b : (..., 4) float
        Unit quaternions (normalized here).
    t : (...) float
        Interpolation parameters, broadcast against ``a`` and ``b``; values outside [0, 1] extrapolate.
    shortest : bool
        Take the shorter of the two arcs.

    Returns
    -------
    q : (..., 4) float
        Unit quaternions.
    """
    a, b, t, d = _interpolation_keys(a, b, t, shortest)
    d = np.clip(d, -1.0, 1.0)
    omega = np.arccos(d)
    so = np.sin(omega)
    small = so < 1e-9
    so_safe = np.where(small, 1.0, so)
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / so_safe)
    wb = np.where(small, t, np.sin(t * omega) / so_safe)
    q = wa * a + wb * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_nlerp(a: ArrayLike, b: ArrayLike, t: ArrayLike, shortest: bool = True) -> np.ndarray:
    r"""Normalized linear interpolation: the chord from ``a`` to ``b``, pushed back onto the unit sphere.

    .. math:: \operatorname{nlerp}(a, b, t) = \frac{(1-t)\,a + t\,b}{\lVert (1-t)\,a + t\,b \rVert}

    It passes through the same rotations as :func:`quat_slerp`, but not at constant angular speed.
    With :math:`\cos\Omega = a\cdot b`, its arc on the unit sphere grows at
    :math:`\sin\Omega \,/\, \lVert (1-t)\,a + t\,b \rVert^2` radians per unit of t: :math:`\sin\Omega`
    at the ends and :math:`2\tan(\Omega/2)` at :math:`t = 1/2`, against slerp's constant :math:`\Omega`
    (the rotation angle moves twice as fast as the arc, :math:`q` holding half angles).

    With ``shortest=True`` (the default) ``b`` is negated when :math:`a\cdot b < 0` (the same rotation,
    the shorter arc); at :math:`a\cdot b = 0` ``b`` is kept as given.

    Parameters
    ----------
    a, b : (..., 4) float
        Unit quaternions (normalized here).
    t : (...) float
        Interpolation parameters, broadcast against ``a`` and ``b``.
    shortest : bool
        Take the shorter of the two arcs.

    Returns
    -------
    q : (..., 4) float
        Unit quaternions.

    Raises
    ------
    QuaternionError
        Where the blend is zero, which happens only for ``b = -a`` at ``t = 1/2`` with
        ``shortest=False``: the two signs of one rotation cancel.
    """
    a, b, t, _ = _interpolation_keys(a, b, t, shortest)
    q = (1.0 - t) * a + t * b
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise QuaternionError(
            f"nlerp: the blend{_at_index(n[..., 0] < _EPS)} is zero: b = -a (the same rotation, opposite "
            "signs) cancels at t = 1/2; use shortest=True, which flips b first"
        )
    return q / n


# --------------------------------------------------------------------------------------------------
# 4x4 matrices
# --------------------------------------------------------------------------------------------------


def trs_to_matrix(translation: ArrayLike | None = None, rotation: ArrayLike | None = None,
                  scale: ArrayLike | None = None) -> np.ndarray:
    r"""Homogeneous matrices :math:`M = T\,R\,S` from translations, quaternions and scales.

    .. math:: M = \begin{pmatrix} R\,\operatorname{diag}(s) & t \\ 0 & 1 \end{pmatrix}

    Parameters
    ----------
    translation : (..., 3) float, optional
        Defaults to zero.
    rotation : (..., 4) float, optional
        Quaternions ``(w, x, y, z)``, normalized here; defaults to the identity.
    scale : (..., 3) float or (...) float, optional
        Per-axis scale, or one uniform scale; defaults to 1.

    Returns
    -------
    M : (..., 4, 4) float
        Batched over the broadcast of the three inputs.
    """
    t = np.zeros(3) if translation is None else _array(translation, "translation", (3,))
    q = quat_identity() if rotation is None else quat_normalize(rotation, "rotation")
    if scale is None:
        s = np.ones(3)
    else:
        s = np.asarray(scale, dtype=np.float64)
        if s.ndim == 0 or s.shape[-1] != 3:
            s = np.repeat(s[..., None], 3, axis=-1)
        s = _array(s, "scale", (3,))
    batch = np.broadcast_shapes(t.shape[:-1], q.shape[:-1], s.shape[:-1])
    m = np.zeros(batch + (4, 4))
    m[..., :3, :3] = quat_to_matrix(q) * s[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def matrix_to_trs(m: ArrayLike, shear_tol: float = 1e-4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Translation, rotation and scale of affine matrices :math:`M = T R S` without shear.

    The scale of each axis is the length of the matching column of the 3x3 block. A matrix with a
    negative determinant (a mirror) gets a negative x scale, so that ``R`` stays a proper rotation and
    ``trs_to_matrix(*matrix_to_trs(m))`` gives ``m`` back.

    Parameters
    ----------
    m : (..., 4, 4) float
        Affine matrices whose last row is ``(0, 0, 0, 1)``.
    shear_tol : float
        Largest cosine allowed between two columns of the 3x3 block.

    Returns
    -------
    translation : (..., 3) float
    rotation : (..., 4) float
        Unit quaternions with ``w >= 0``.
    scale : (..., 3) float

    Raises
    ------
    MatrixError
        If a matrix has a zero scale (no rotation can be recovered) or shear (no T R S gives it).
    """
    m = _array(m, "m", (4, 4))
    a = m[..., :3, :3]
    s = np.linalg.norm(a, axis=-2)
    if np.any(s < _EPS):
        raise MatrixError(f"m: matrix{_at_index(np.any(s < _EPS, axis=-1))} has a zero scale; no rotation to recover")
    unit = a / np.linalg.norm(a, axis=-2, keepdims=True)
    gram = np.swapaxes(unit, -1, -2) @ unit
    # A sheared block has non-orthogonal columns: no T R S reproduces it, so say so instead of
    # returning a rotation that is silently wrong.
    sheared = np.abs(gram - np.eye(3)).max(axis=(-1, -2)) > shear_tol
    if np.any(sheared):
        raise MatrixError(
            f"m: matrix{_at_index(sheared)} has shear (its 3x3 columns are not orthogonal), "
            "so it is not T R S; remove the shear or keep the matrix as it is"
        )
    det = np.linalg.det(a)
    s = np.where((det < 0)[..., None] & (np.arange(3) == 0), -s, s)
    r = a / s[..., None, :]
    return m[..., :3, 3].copy(), quat_from_matrix(r), s


def rigid_inverse(m: ArrayLike) -> np.ndarray:
    r"""Inverses of rigid transforms, cheaply: :math:`\begin{pmatrix}R & t\\0&1\end{pmatrix}^{-1} = \begin{pmatrix}R^T & -R^T t\\0&1\end{pmatrix}`.

    Parameters
    ----------
    m : (..., 4, 4) float
        Rotation plus translation only; for scaled matrices use ``numpy.linalg.inv``.

    Returns
    -------
    m_inv : (..., 4, 4) float
    """
    m = _array(m, "m", (4, 4))
    r = m[..., :3, :3]
    rt = np.swapaxes(r, -1, -2)
    out = np.zeros_like(m)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rt, m[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def transform_points(m: ArrayLike, p: ArrayLike) -> np.ndarray:
    """Apply homogeneous matrices to points, :math:`p' = M p` with :math:`w = 1`.

    Parameters
    ----------
    m : (..., 4, 4) float
    p : (..., 3) float
        Broadcast against ``m``'s batch.

    Returns
    -------
    p_new : (..., 3) float
    """
    m = _array(m, "m", (4, 4))
    p = _array(p, "p", (3,))
    return np.einsum("...ij,...j->...i", m[..., :3, :3], p) + m[..., :3, 3]


# --------------------------------------------------------------------------------------------------
# Dual quaternions: (..., 8) = real (w, x, y, z), then dual (w, x, y, z)
# --------------------------------------------------------------------------------------------------


def dq_identity(shape: tuple[int, ...] | int = ()) -> np.ndarray:
    """Identity dual quaternions ``(1, 0, 0, 0, 0, 0, 0, 0)``.

    Returns
    -------
    dq : (*shape, 8) float
    """
    shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
    dq = np.zeros(shape + (8,))
    dq[..., 0] = 1.0
    return dq


def _pure(t: np.ndarray) -> np.ndarray:
    return np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], axis=-1)


def dq_from_rotation_translation(rotation: ArrayLike, translation: ArrayLike) -> np.ndarray:
    r"""Unit dual quaternions :math:`\hat Q = \hat q + \varepsilon r` with :math:`r = \tfrac12 t\,\hat q`.

    The transform rotates first, then translates: :math:`v' = R v + t`.

    Parameters
    ----------
    rotation : (..., 4) float
        Quaternions ``(w, x, y, z)``, normalized here.
    translation : (..., 3) float

    Returns
    -------
    dq : (..., 8) float
    """
    q = quat_normalize(rotation, "rotation")
    t = _array(translation, "translation", (3,))
    batch = np.broadcast_shapes(q.shape[:-1], t.shape[:-1])
    q = np.broadcast_to(q, batch + (4,))
    t = np.broadcast_to(t, batch + (3,))
    r = 0.5 * quat_multiply(_pure(t), q)
    return np.concatenate([q, r], axis=-1)


def dq_to_rotation_translation(dq: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    r"""Rotation and translation of unit dual quaternions, :math:`t = 2\,r\,\hat q^*`.

    Parameters
    ----------
    dq : (..., 8) float
        Unit dual quaternions (normalized here).

    Returns
    -------
    rotation : (..., 4) float
    translation : (..., 3) float
    """
    dq = dq_normalize(dq)
    q, r = dq[..., :4], dq[..., 4:]
    t = 2.0 * quat_multiply(r, quat_conjugate(q))
    return q, t[..., 1:]


def is_rigid(m: ArrayLike, atol: float = RIGID_ATOL) -> np.ndarray:
    r"""Whether 4x4 matrices are rigid transforms (rotation and translation only).

    Rigid means: the 3x3 block :math:`R` is a rotation, :math:`\max|R^T R - I| \le` ``atol`` and
    :math:`\det R > 0` (no scale, shear or mirror), and the last row is ``(0, 0, 0, 1)`` within ``atol``.

    Parameters
    ----------
    m : (..., 4, 4) float
    atol : float
        Largest deviation accepted (see :data:`RIGID_ATOL`).

    Returns
    -------
    rigid : (...) bool
    """
    m = _array(m, "m", (4, 4))
    return ~_not_rigid(m, atol)


def _not_rigid(m: np.ndarray, atol: float) -> np.ndarray:
    # Column dot products and the triple product on (...,) arrays: a third of the cost of batched
    # 3x3 matrix products and determinants, so that the check stays cheap beside the conversion.
    x, y, z = m[..., :3, 0], m[..., :3, 1], m[..., :3, 2]
    dots = [np.einsum("...i,...i->...", a, b) for a, b in ((x, x), (y, y), (z, z), (x, y), (x, z), (y, z))]
    err = np.maximum.reduce([np.abs(dots[0] - 1.0), np.abs(dots[1] - 1.0), np.abs(dots[2] - 1.0), *map(np.abs, dots[3:])])
    det = np.einsum("...i,...i->...", x, np.cross(y, z))
    row = np.abs(m[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    return (err > atol) | (det < 0) | (row > atol)


def _rigidity_problem(m: np.ndarray, bad: np.ndarray, atol: float) -> str:
    """The message for the first matrix that is not rigid: which one, what is wrong, and the fix."""
    idx = tuple(int(i) for i in np.argwhere(bad)[0]) if bad.ndim else ()
    one = m[idx]
    where = f"matrix at index {idx}" if idx else "the matrix"
    r = one[:3, :3]
    if np.abs(one[3] - [0.0, 0.0, 0.0, 1.0]).max() > atol:
        what, fix = f"its last row is {one[3].tolist()}, not 0 0 0 1", "is it transposed? coursekit's matrices act on column vectors"
    elif np.linalg.det(r) < 0:
        what, fix = "its 3x3 block is a mirror (negative determinant)", "no rotation gives a mirror: remove the reflection"
    else:
        sv = np.linalg.svd(r, compute_uv=False)
        what = f"its 3x3 block has scale or shear (singular values {np.round(sv, 6).tolist()}, not 1 1 1)"
        fix = "split the scale off first (coursekit.transforms.matrix_to_trs or coursekit.skinning.split_scale)"
    return f"m: {where} is not rigid: {what}; {fix} (a dual quaternion holds only a rotation and a translation; atol={atol:g})"


def dq_from_matrix(m: ArrayLike, *, check: bool = True, atol: float = RIGID_ATOL) -> np.ndarray:
    r"""Unit dual quaternions of rigid 4x4 matrices.

    The rotation comes from :func:`quat_from_matrix` (Shepperd's method, :math:`w \ge 0`), the
    translation from the last column: :math:`\hat Q = q + \varepsilon\,\tfrac12 t\,q`.

    Parameters
    ----------
    m : (..., 4, 4) float
        Rotation plus translation only.
    check : bool
        Refuse matrices that are not rigid (:func:`is_rigid`): a dual quaternion cannot hold scale,
        shear or a mirror, and without the check they would silently give a wrong rotation. Pass
        ``False`` only for matrices already checked (the check is one batched product per call).
    atol : float
        Tolerance of the check (see :data:`RIGID_ATOL`).

    Returns
    -------
    dq : (..., 8) float
        With ``w >= 0`` in the real part.

    Raises
    ------
    DualQuaternionError
        If a matrix is not rigid (with ``check``), naming its index, what is wrong and the fix.
    ShapeError
        If the shape is not ``(..., 4, 4)`` or an entry is NaN or infinite.
    """
    m = _array(m, "m", (4, 4))
    if check:
        bad = _not_rigid(m, atol)
        if np.any(bad):
            raise DualQuaternionError(_rigidity_problem(m, bad, atol))
    return dq_from_rotation_translation(quat_from_matrix(m[..., :3, :3]), m[..., :3, 3])


def dq_to_matrix(dq: ArrayLike) -> np.ndarray:
    """Rigid 4x4 matrices of unit dual quaternions.

    Parameters
    ----------
    dq : (..., 8) float
        Normalized here.

    Returns
    -------
    m : (..., 4, 4) float
    """
    q, t = dq_to_rotation_translation(dq)
    return trs_to_matrix(t, q)


def dq_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    r"""Dual quaternion products :math:`(a_q + \varepsilon a_r)(b_q + \varepsilon b_r) = a_q b_q + \varepsilon(a_q b_r + a_r b_q)`.

    The product applies ``b`` first, then ``a``, as with matrices.

    Parameters
    ----------
    a, b : (..., 8) float

    Returns
    -------
    ab : (..., 8) float
    """
    a = _array(a, "a", (8,))
    b = _array(b, "b", (8,))
    aq, ar = a[..., :4], a[..., 4:]
    bq, br = b[..., :4], b[..., 4:]
    return np.concatenate([quat_multiply(aq, bq), quat_multiply(aq, br) + quat_multiply(ar, bq)], axis=-1)


def dq_quaternion_conjugate(dq: ArrayLike) -> np.ndarray:
    r"""Quaternion conjugate of both parts, :math:`\hat Q^* = q^* + \varepsilon r^*`; the inverse of a unit dual quaternion."""
    dq = _array(dq, "dq", (8,))
    return dq * np.array([1.0, -1, -1, -1, 1, -1, -1, -1])


def dq_dual_conjugate(dq: ArrayLike) -> np.ndarray:
    r"""Dual-number conjugate, :math:`\bar Q = q - \varepsilon r`."""
    dq = _array(dq, "dq", (8,))
    return dq * np.array([1.0, 1, 1, 1, -1, -1, -1, -1])


def dq_combined_conjugate(dq: ArrayLike) -> np.ndarray:
    r"""Both conjugates at once, :math:`\bar Q^* = q^* - \varepsilon r^*`; maps a point :math:`1 + \varepsilon p` via :math:`Q\,P\,\bar Q^*`."""
    dq = _array(dq, "dq", (8,))
    return dq * np.array([1.0, -1, -1, -1, -1, 1, 1, 1])


dq_conjugate = dq_quaternion_conjugate


def dq_is_unit(dq: ArrayLike, atol: float = 1e-6) -> np.ndarray:
    r"""Whether dual quaternions are unit: :math:`\lVert q\rVert = 1` and :math:`q\cdot r = 0`.

    Returns
    -------
    unit : (...) bool
    """
    dq = _array(dq, "dq", (8,))
    q, r = dq[..., :4], dq[..., 4:]
    return (np.abs(np.linalg.norm(q, axis=-1) - 1.0) <= atol) & (np.abs(np.sum(q * r, axis=-1)) <= atol)


def dq_normalize(dq: ArrayLike) -> np.ndarray:
    r"""Unit dual quaternions: divide by the real part's norm, then remove the dual part's component along the real part.

    .. math:: q' = q/\lVert q\rVert,\qquad r' = r/\lVert q\rVert - (q'\cdot r/\lVert q\rVert)\,q'

    The second step enforces :math:`q'\cdot r' = 0`, so the result is an exact rigid transform even when
    the input is a weighted blend.

    Parameters
    ----------
    dq : (..., 8) float
        Dual quaternions with nonzero real part.

    Returns
    -------
    dq : (..., 8) float

    Raises
    ------
    DualQuaternionError
        If a real part is zero (a blend whose influences cancel exactly), naming its index.
    """
    try:
        dq = _array(dq, "dq", (8,))
    except ShapeError as e:
        raise DualQuaternionError(str(e)) from None
    q, r = dq[..., :4], dq[..., 4:]
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < _EPS):
        raise DualQuaternionError(
            f"dq: dual quaternion{_at_index(n[..., 0] < _EPS)} has a zero real part and encodes no "
            "transform (the identity is (1, 0, 0, 0, 0, 0, 0, 0))"
        )
    q = q / n
    r = r / n
    r = r - np.sum(q * r, axis=-1, keepdims=True) * q
    return np.concatenate([q, r], axis=-1)


def dq_transform_points(dq: ArrayLike, p: ArrayLike) -> np.ndarray:
    r"""Transform points by unit dual quaternions: :math:`p' = R(q)\,p + t`, :math:`t = 2\,r\,q^*`.

    Expanded as in Kavan et al. (2007), Algorithm 1, without building a matrix:
    :math:`p' = p + 2\vec q\times(\vec q\times p + w p) + 2(w\vec r - r_w\vec q + \vec q\times\vec r)`.

    Parameters
    ----------
    dq : (..., 8) float
        Unit dual quaternions; they are not re-normalized, call :func:`dq_normalize` first for blends.
    p : (..., 3) float
        Points, broadcast against ``dq``.

    Returns
    -------
    p_new : (..., 3) float
    """
    dq = _array(dq, "dq", (8,))
    p = _array(p, "p", (3,))
    w = dq[..., 0:1]
    v = dq[..., 1:4]
    rw = dq[..., 4:5]
    rv = dq[..., 5:8]
    rotated = p + 2.0 * np.cross(v, np.cross(v, p) + w * p)
    trans = 2.0 * (w * rv - rw * v + np.cross(v, rv))
    return rotated + trans


# --------------------------------------------------------------------------------------------------
# Screw motion (Chasles): every rigid motion is a rotation about a line and a slide along it
# --------------------------------------------------------------------------------------------------


class ScrewParameters(NamedTuple):
    r"""A screw motion: turn by ``angle`` about the line through ``point`` with direction ``axis``, slide by ``slide`` along it.

    Attributes
    ----------
    axis : (..., 3) float
        Unit direction :math:`\hat n` of the screw axis (right-handed with ``angle``).
    point : (..., 3) float
        The point of the axis closest to the origin, :math:`p\cdot\hat n = 0`.
    angle : (...) float
        Rotation :math:`\theta` about the axis, radians.
    slide : (...) float
        Translation :math:`d` along :math:`\hat n`, in the units of the translation.
    """

    axis: np.ndarray
    point: np.ndarray
    angle: np.ndarray
    slide: np.ndarray

    @property
    def pitch(self) -> np.ndarray:
        r"""Slide per radian of turn, :math:`h = d/\theta`: 0 for a pure rotation, ``inf`` for a pure translation (0 for the identity)."""
        angle, slide = np.asarray(self.angle, dtype=np.float64), np.asarray(self.slide, dtype=np.float64)
        turns = angle != 0.0
        return np.where(turns, slide / np.where(turns, angle, 1.0), np.where(slide != 0.0, np.inf, 0.0))


def _unit_dq(dq: ArrayLike, name: str) -> np.ndarray:
    try:
        a = _array(dq, name, (8,))
    except ShapeError as e:
        raise DualQuaternionError(str(e)) from None
    bad = ~dq_is_unit(a, atol=1e-6)
    if np.any(bad):
        raise DualQuaternionError(
            f"{name}: the dual quaternion{_at_index(bad)} is not unit (|q| = 1 and q·r = 0 are both needed "
            "for a rigid motion); call coursekit.transforms.dq_normalize first"
        )
    return a


def dq_screw_parameters(dq: ArrayLike) -> ScrewParameters:
    r"""The screw of unit dual quaternions: axis direction, a point on the axis, angle and slide (Chasles' theorem).

    With :math:`\hat Q = q + \varepsilon r`, :math:`q = (\cos\frac\theta2, \hat n\sin\frac\theta2)` and
    :math:`t = 2\,r\,q^*`, the motion :math:`x \mapsto R x + t` is the same as a turn by :math:`\theta` about
    the line :math:`\{p + s\hat n\}` followed by a slide :math:`d` along it,
    :math:`x \mapsto R\,(x - p) + p + d\,\hat n`, where

    .. math::

        \theta = 2\operatorname{atan2}(|\vec q|, w),\quad \hat n = \frac{\vec q}{|\vec q|},\quad
        d = t\cdot\hat n,\quad
        p = \tfrac12\Bigl(t - d\,\hat n + \cot\tfrac\theta2\;\hat n\times t\Bigr).

    The same four numbers make the dual angle :math:`\hat\theta = \theta + \varepsilon d` and the dual
    axis :math:`\hat{\mathbf n} = \hat n + \varepsilon\,(p\times\hat n)` (the axis line in Plücker
    coordinates), and then :math:`\hat Q = \cos\frac{\hat\theta}2 + \hat{\mathbf n}\sin\frac{\hat\theta}2`.

    Conventions: :math:`\hat Q` and :math:`-\hat Q` are one motion; the one with :math:`w \ge 0` is read, so
    :math:`\theta\in[0, \pi]`. At :math:`w = 0` (a half turn, where :math:`\hat n` and :math:`-\hat n` are
    equally good) the given sign is kept. A pure translation (:math:`\vec q = 0`) has ``angle = 0``,
    ``axis`` :math:`t/|t|`, ``point`` 0 and ``slide`` :math:`|t|`; the identity has axis ``(1, 0, 0)``.
    pytransform3d's ``screw_parameters_from_dual_quaternion`` returns the same point and axis with the
    pitch :math:`h = d/\theta` instead of :math:`d` (``inf`` and :math:`\theta = |t|` for translations).

    Parameters
    ----------
    dq : (..., 8) float
        Unit dual quaternions (real part first).

    Returns
    -------
    ScrewParameters
        ``axis (..., 3)``, ``point (..., 3)``, ``angle (...)``, ``slide (...)``; ``.pitch`` gives :math:`d/\theta`.

    Raises
    ------
    DualQuaternionError
        If a dual quaternion is not unit, naming its index.
    """
    a = _unit_dq(dq, "dq")
    a = np.where(a[..., :1] < 0.0, -a, a)
    q, r = a[..., :4], a[..., 4:]
    t = 2.0 * quat_multiply(r, quat_conjugate(q))[..., 1:]
    v, w = q[..., 1:], q[..., 0]
    s = np.linalg.norm(v, axis=-1)
    turns = s >= _AXIS_EPS
    s_safe = np.where(turns, s, 1.0)
    n_rot = v / s_safe[..., None]
    t_len = np.linalg.norm(t, axis=-1)
    moves = t_len >= _EPS
    n_tr = np.where(moves[..., None], t / np.where(moves, t_len, 1.0)[..., None], np.array([1.0, 0.0, 0.0]))
    axis = np.where(turns[..., None], n_rot, n_tr)
    angle = np.where(turns, 2.0 * np.arctan2(s, w), 0.0)
    slide = np.where(turns, np.sum(t * n_rot, axis=-1), t_len)
    cot_half = w / s_safe
    point = 0.5 * (t - slide[..., None] * axis + cot_half[..., None] * np.cross(axis, t))
    point = np.where(turns[..., None], point, 0.0)
    return ScrewParameters(axis, point, angle, slide)


def dq_from_screw_parameters(axis: ArrayLike, point: ArrayLike, angle: ArrayLike, slide: ArrayLike) -> np.ndarray:
    r"""Unit dual quaternions of screw motions: turn by ``angle`` about the line through ``point`` along ``axis``, slide by ``slide``.

    The motion is :math:`x \mapsto R\,(x - p) + p + d\,\hat n`, i.e. rotation :math:`R` (``angle`` about
    :math:`\hat n`) and translation

    .. math:: t = d\,\hat n + (I - R)\,p_\perp = d\,\hat n + 2\sin^2\tfrac\theta2\,p_\perp - \sin\theta\;\hat n\times p_\perp,
              \qquad p_\perp = p - (p\cdot\hat n)\,\hat n,

    encoded as :math:`\hat Q = q + \varepsilon\,\tfrac12 t\,q` (written with :math:`\sin^2` rather than
    :math:`1 - \cos\theta` so that a tiny turn about a far-away axis keeps its digits). The inverse of
    :func:`dq_screw_parameters` (up to the sign of the result).

    Parameters
    ----------
    axis : (..., 3) float
        Direction, normalized here; must not be zero.
    point : (..., 3) float
        Any point on the axis.
    angle : (...) float
        Radians, right-handed about ``axis``.
    slide : (...) float
        Translation along ``axis``.

    Returns
    -------
    dq : (..., 8) float
        Unit dual quaternions, batched over the broadcast of the inputs.

    Raises
    ------
    QuaternionError
        A zero axis.
    ShapeError
        Bad shapes, NaN or infinity.
    """
    axis = _array(axis, "axis", (3,))
    point = _array(point, "point", (3,))
    angle = np.asarray(angle, dtype=np.float64)
    slide = np.asarray(slide, dtype=np.float64)
    if not (np.all(np.isfinite(angle)) and np.all(np.isfinite(slide))):
        raise ShapeError("angle, slide: contain NaN or infinity")
    q = quat_from_axis_angle(axis, angle)
    n = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    p_perp = point - np.sum(point * n, axis=-1, keepdims=True) * n
    half = 0.5 * angle[..., None]
    t = (slide[..., None] * n + 2.0 * np.sin(half) ** 2 * p_perp - np.sin(angle)[..., None] * np.cross(n, p_perp))
    return dq_from_rotation_translation(q, t)


def dq_power(dq: ArrayLike, t: ArrayLike) -> np.ndarray:
    r""":math:`\hat Q^t`: the same screw, ``t`` of the way: angle and slide times ``t``, axis unchanged.

    .. math:: \hat Q^t = \cos\frac{t\hat\theta}2 + \hat{\mathbf n}\sin\frac{t\hat\theta}2

    Read with :math:`w \ge 0` (:func:`dq_screw_parameters`), so :math:`\hat Q^t` turns the short way,
    at most :math:`t\pi`.

    Parameters
    ----------
    dq : (..., 8) float
        Unit dual quaternions.
    t : (...) float
        Exponents, broadcast against ``dq``.

    Returns
    -------
    dq_t : (..., 8) float
    """
    screw = dq_screw_parameters(dq)
    t = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise ShapeError("t: contains NaN or infinity")
    return dq_from_screw_parameters(screw.axis, screw.point, t * screw.angle, t * screw.slide)


def dq_sclerp(a: ArrayLike, b: ArrayLike, t: ArrayLike, shortest: bool = True) -> np.ndarray:
    r"""Screw linear interpolation, :math:`\operatorname{ScLERP}(a, b, t) = a\,(a^* b)^t`: one constant screw from ``a`` to ``b``.

    :math:`a^* b` is the motion from ``a`` to ``b`` in ``a``'s frame; raising it to :math:`t` turns and
    slides a fraction :math:`t` of the way about its fixed axis, at constant speed, so every point of
    the body moves on one helix. The normalized linear blend
    :math:`\operatorname{normalize}((1-t)\,a + t\,b)` (Kavan's DLB, what DQS does) is a fast
    approximation of it.

    With ``shortest=True`` (the default) ``b`` is negated when :math:`q_a\cdot q_b < 0` (the same motion,
    the shorter screw); at :math:`q_a\cdot q_b = 0` (a half turn apart) ``b`` keeps its given sign, as in
    :func:`quat_slerp` and ``DualQuaternion.sclerp``.

    Parameters
    ----------
    a, b : (..., 8) float
        Unit dual quaternions.
    t : (...) float
        Interpolation parameters, broadcast against ``a`` and ``b``; values outside [0, 1] extrapolate.
    shortest : bool
        Take the shorter of the two screws.

    Returns
    -------
    dq : (..., 8) float
        Unit dual quaternions.

    Raises
    ------
    DualQuaternionError
        If ``a`` or ``b`` is not unit.
    """
    a = _unit_dq(a, "a")
    b = _unit_dq(b, "b")
    if shortest:
        b = np.where(np.sum(a[..., :4] * b[..., :4], axis=-1, keepdims=True) < 0.0, -b, b)
    rel = dq_multiply(dq_quaternion_conjugate(a), b)
    if not shortest:
        # a* b with w < 0 is the long screw; dq_power would read -(a* b), the short one
        screw = _screw_as_given(rel)
        t_ = np.asarray(t, dtype=np.float64)
        step = dq_from_screw_parameters(screw.axis, screw.point, t_ * screw.angle, t_ * screw.slide)
    else:
        step = dq_power(rel, t)
    return dq_multiply(a, step)


def _screw_as_given(dq: np.ndarray) -> ScrewParameters:
    """Screw parameters without choosing w >= 0: an angle in [0, 2 pi), the long way where w < 0."""
    s = dq_screw_parameters(dq)
    flipped = dq[..., 0] < 0.0
    # -Q read with w >= 0 turned by theta about n; Q itself turns by 2 pi - theta about -n, same point and slide along -n
    axis = np.where(flipped[..., None], -s.axis, s.axis)
    angle = np.where(flipped, 2.0 * np.pi - s.angle, s.angle)
    slide = np.where(flipped, -s.slide, s.slide)
    return ScrewParameters(axis, s.point, angle, slide)
