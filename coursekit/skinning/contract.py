r"""The one input contract of every skinning method (rigid bind, LBS, DQS and their normals).

Every method takes the same four things, checked here in the same order with the same errors:

1. ``skin : (j, 4, 4) float``, the skinning matrices :math:`S = K B`, one per joint. A single ``(4, 4)``
   matrix is refused (with the hint ``skin[None]``): a skin is a stack, and guessing would hide a
   forgotten joint axis. Every matrix must be finite and affine, last row ``(0, 0, 0, 1)``: the methods
   read only the top three rows, so a projective or transposed matrix would otherwise be skinned
   silently wrong. (:class:`~coursekit.errors.SkinError`; a wrong last row is a
   :class:`~coursekit.errors.MatrixError`.) DQS also takes ``(j, 8)`` unit dual quaternions.
2. ``vertices : (v, 3) float`` (or normals), finite (:class:`~coursekit.errors.ShapeError`).
3. ``joints : (v, k) int`` and ``weights : (v, k) float``, one row per vertex, indices in ``0 .. j-1``,
   weights finite, non-negative, rows summing to 1 unless ``normalize=True``
   (:func:`~coursekit.skinning.weights.validate_weights`, :class:`~coursekit.errors.WeightsError`).
   A rigid bind passes ``weights=None`` and ``joints (v,)`` (or ``(v, 1)``): one joint per vertex.

What a method adds on top is its own: DQS's rigidity check on the matrices
(:func:`coursekit.transforms.is_rigid`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import MatrixError, ShapeError, SkinError, WeightsError
from .weights import WEIGHT_SUM_ATOL, validate_weights

__all__ = ["SkinInputs", "check_skin_inputs", "check_skin", "check_points", "check_influences", "strongest_influence",
           "output_buffer"]

#: How far the last row of a skin matrix may be from (0, 0, 0, 1).
AFFINE_ATOL = 1e-9


class SkinInputs(NamedTuple):
    """Checked skinning inputs, as the fast paths want them."""

    #: (v, 3) float64 vertices or normals
    points: np.ndarray
    #: (v, k) int joint indices (k = 1 for a rigid bind)
    joints: np.ndarray
    #: (v, k) float64 weights (ones for a rigid bind)
    weights: np.ndarray
    #: (j, 4, 4) float64 skinning matrices, or (j, 8) unit-norm-unchecked dual quaternions for DQS
    skin: np.ndarray


def check_skin(skin: ArrayLike, *, dual_quaternions: bool = False) -> np.ndarray:
    """The skinning matrices as a ``(j, 4, 4)`` float64 array, or a :class:`SkinError` / :class:`MatrixError`.

    Parameters
    ----------
    skin : (j, 4, 4) float
        :math:`S = K B` per joint.
    dual_quaternions : bool
        Also accept ``(j, 8)`` dual quaternions (DQS); they are returned finite but otherwise unchecked.

    Returns
    -------
    skin : (j, 4, 4) or (j, 8) float64
    """
    try:
        S = np.asarray(skin, dtype=np.float64)
    except (TypeError, ValueError):
        raise SkinError("skin: cannot read the skinning matrices as numbers; give a (j, 4, 4) float array") from None
    dq = dual_quaternions and S.ndim == 2 and S.shape[1] == 8
    if not dq and (S.ndim != 3 or S.shape[1:] != (4, 4)):
        raise SkinError(
            f"skin: expected (j, 4, 4) skinning matrices S = K B, one per joint, got shape {S.shape}"
            + (" (a single matrix? wrap it: skin[None])" if S.shape == (4, 4) else "")
        )
    if S.shape[0] == 0:
        raise SkinError("skin: no skinning matrices (j = 0); give one (4, 4) matrix per joint")
    if not np.all(np.isfinite(S)):  # one flat pass; a per-row reduction over a short axis is 50x slower
        j = int(np.argwhere(~np.isfinite(S))[0, 0])
        raise SkinError(f"skin: {'dual quaternion' if dq else 'matrix'} {j} contains NaN or infinity")
    if not dq:
        bad = np.abs(S[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > AFFINE_ATOL
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise MatrixError(
                f"skin: matrix {j} has last row {S[j, 3].tolist()}, not (0, 0, 0, 1); skinning needs affine "
                "matrices (is it transposed? coursekit's matrices act on column vectors)"
            )
    return S


def check_points(points: ArrayLike, name: str = "vertices", finite: bool = True) -> np.ndarray:
    """Vertices (or normals) as a finite ``(v, 3)`` float64 array, or a :class:`ShapeError` naming the first bad one.

    ``finite=False`` checks the shape only, for a caller that checks finiteness in a pass of its own
    (the compiled LBS kernel, which reads every coordinate anyway) and calls this again to raise.
    """
    try:
        V = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError(f"{name}: cannot read as numbers; give a (v, 3) float array") from None
    if V.ndim != 2 or V.shape[1] != 3:
        raise ShapeError(f"{name}: expected shape (v, 3), got {V.shape}")
    if finite and not np.all(np.isfinite(V)):  # one flat pass; the row is looked for only on failure
        i = int(np.argwhere(~np.isfinite(V))[0, 0])
        raise ShapeError(f"{name}: vertex {i} is {V[i].tolist()}, which has NaN or infinity")
    return V


def output_buffer(out: np.ndarray | None, like: np.ndarray, **inputs: np.ndarray) -> np.ndarray:
    """The ``(v, 3)`` array a skinning function writes into: ``out`` once checked, or a new one like ``like``.

    A frame loop passes the same ``out`` every frame, as an engine keeps one vertex buffer: no new
    allocation (and no page faults on a fresh 24 MB at a million vertices) per frame.

    Raises
    ------
    ShapeError
        ``out`` is not a writeable, C-ordered float64 array of ``like``'s shape, or shares memory with
        one of ``inputs`` (name=array), which the skinning still reads while it writes.
    """
    if out is None:
        return np.empty(like.shape, dtype=np.float64)
    if not (isinstance(out, np.ndarray) and out.shape == like.shape and out.dtype == np.float64
            and out.flags.c_contiguous and out.flags.writeable):
        got = f"{out.dtype} {out.shape}" if isinstance(out, np.ndarray) else type(out).__name__
        raise ShapeError(f"out: expected a writeable C-ordered float64 array of shape {like.shape}, got {got}; "
                         f"make it once with np.empty({like.shape}) and pass it every frame")
    for name, a in inputs.items():
        if a is not None and np.may_share_memory(out, a):
            raise ShapeError(f"out: shares memory with {name}, which skinning reads while it writes; pass a separate array")
    return out


def _quick_ok(J: np.ndarray, W: np.ndarray, joint_count: int, vertex_count: int, atol: float) -> bool:
    """A cheap vectorized pass of the same rules as :func:`validate_weights`, for the common valid case.

    The full check copies and scans the arrays several times; on a million vertices that is as long as
    skinning them. When this passes the influences are valid by the same rules; when it fails the full
    check names the problem.
    """
    if not (J.ndim == 2 and J.shape == W.shape and J.shape[0] == vertex_count and J.size):
        return False
    if not (np.issubdtype(J.dtype, np.integer) and W.dtype == np.float64):
        return False
    # As unsigned integers, negative indices become huge: one max checks both ends of the range.
    Ju = J.view(J.dtype.str.replace("i", "u")) if J.dtype.kind == "i" else J
    with np.errstate(invalid="ignore"):
        sums = W @ np.ones(W.shape[1])
        return bool(Ju.max() < joint_count and W.min() >= 0.0 and np.abs(sums - 1.0).max() <= atol)


def check_influences(
    joints: ArrayLike,
    weights: ArrayLike | None,
    joint_count: int,
    vertex_count: int,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    validate: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Joint indices and weights as ``(v, k)`` arrays, checked as chapter 06 checks them.

    Parameters
    ----------
    joints : (v, k) int, or (v,) int for a rigid bind
    weights : (v, k) float, or None for a rigid bind (one joint per vertex, weight 1)
    joint_count, vertex_count : int
        j skin matrices and v vertices.
    normalize : bool
        Rescale weight rows to sum to 1 instead of rejecting them.
    atol : float
        Tolerance on the row sums.
    validate : bool
        False trusts the weights (a frame loop that checked them once); shapes and the index type are
        still checked here, and the fast paths still guard the index range.

    Returns
    -------
    joints : (v, k) int
    weights : (v, k) float64
    """
    if weights is None:
        J = np.asarray(joints)
        if J.ndim == 2 and J.shape[1] == 1:
            J = J[:, 0]
        if J.ndim != 1:
            raise WeightsError(
                f"joint: a rigid bind has one joint per vertex, shape (v,); got {J.shape} (use lbs for several)"
            )
        return validate_weights(J, np.ones(J.shape), joint_count, vertex_count=vertex_count)
    if not validate:
        J = np.asarray(joints)
        W = np.asarray(weights, dtype=np.float64)
        if J.ndim == 1:
            J, W = J[:, None], (W[:, None] if W.ndim == 1 else W)
        if J.ndim != 2 or J.shape != W.shape or J.shape[0] != vertex_count:
            raise WeightsError(
                f"joints {J.shape}, weights {W.shape} and {vertex_count} vertices disagree; all need v rows"
            )
        if J.shape[1] == 0:
            raise WeightsError("joints and weights have 0 influences per vertex; every vertex needs at least one")
        if J.size and not np.issubdtype(J.dtype, np.integer):
            raise WeightsError(f"joints: expected integer joint indices, got dtype {J.dtype}")
        return J, (validate_weights(J, W)[1] if normalize else W)
    Ja, Wa = np.asarray(joints), np.asarray(weights)
    if not normalize and _quick_ok(Ja, Wa, joint_count, vertex_count, atol):
        return Ja, Wa
    return validate_weights(joints, weights, joint_count, normalize=normalize, atol=atol, vertex_count=vertex_count)


def check_skin_inputs(
    points: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    name: str = "vertices",
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    validate: bool = True,
    dual_quaternions: bool = False,
) -> SkinInputs:
    """Check the inputs of any skinning method: skin, then points, then influences (see the module docstring).

    Parameters
    ----------
    points : (v, 3) float
        Vertices, or normals (``name="normals"``).
    joints : (v, k) int, or (v,) int with ``weights=None`` (rigid bind)
    weights : (v, k) float or None
    skin : (j, 4, 4) float, or (j, 8) float with ``dual_quaternions=True``
    normalize, atol, validate
        As for :func:`check_influences`.

    Returns
    -------
    SkinInputs
        ``(points, joints, weights, skin)``.

    Raises
    ------
    SkinError, MatrixError
        ``skin`` not a finite stack of affine ``(4, 4)`` matrices.
    ShapeError
        ``points`` not ``(v, 3)`` or not finite.
    WeightsError
        Influences of the wrong shape, out of range, NaN, negative or not summing to 1, naming the vertex.
    """
    S = check_skin(skin, dual_quaternions=dual_quaternions)
    P = check_points(points, name)
    J, W = check_influences(joints, weights, len(S), len(P), normalize=normalize, atol=atol, validate=validate)
    return SkinInputs(P, J, W, S)


def strongest_influence(joints: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """Each vertex's strongest influence: the rigid bind nearest to a weighted one (ties: the first).

    Parameters
    ----------
    joints : (v, k) int or (v,) int
    weights : (v, k) float, optional
        Without weights (or with ``joints (v,)``) the joints are already one per vertex.

    Returns
    -------
    joint : (v,) int
    """
    J = np.asarray(joints)
    if J.ndim == 1 or weights is None:
        return J[:, 0] if J.ndim == 2 and J.shape[1] == 1 else J
    W = np.asarray(weights)
    if W.shape != J.shape:
        raise WeightsError(f"joints {J.shape} and weights {W.shape} differ in shape; give one weight per joint index")
    if J.shape[1] == 0:
        raise WeightsError("joints and weights have 0 influences per vertex; every vertex needs at least one")
    return np.take_along_axis(J, np.argmax(W, axis=1)[:, None], axis=1)[:, 0]
