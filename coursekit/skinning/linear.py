r"""Rigid and linear blend skinning (chapters 05 and 06).

With the skinning matrices :math:`S_n = K_n B_n` of the current pose (:func:`coursekit.skinning_matrices`):

- **rigid bind**, one joint per vertex: :math:`v' = S_n v`;
- **weighted bind**, the skinning equation: :math:`v' = \sum_{0 \le i < k} w_i\, S_{n_i} v`, with
  :math:`\sum_i w_i = 1`;
- **normals** move with the inverse transpose of the (blended) 3x3 block, renormalized:
  :math:`n' \propto (\sum_i w_i A_{n_i})^{-\top} n`. The slides apply the skinning equation to "every
  spatial vector (vertices, normals, ...)"; for a normal that is only right while the matrices are
  rotations. Under a non-uniform scale, or once blended (a blend of rotations is not a rotation), the
  normal must use the inverse transpose, or it stops being perpendicular to the surface.

Vertices are points (homogeneous w = 1), normals are directions (w = 0, no translation). Every function
checks its inputs with :func:`~coursekit.skinning.contract.check_skin_inputs`, the contract that DQS
shares; :mod:`~coursekit.skinning.registry` names the methods.

Every ``*_loop`` function is the slides' per-vertex loop, written for reading; the functions without
``_loop`` compute the same thing batched, in blocks of vertices so that no temporary grows with the
mesh (under 1 MB a block), on up to two threads for big meshes (numpy and scipy's sparse kernels
release the GIL). ``benchmarks/skinning.py`` times :func:`lbs` against libigl and scipy.sparse.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ShapeError, WeightsError
from .contract import check_influences, check_points, check_skin, check_skin_inputs, output_buffer
from .weights import WEIGHT_SUM_ATOL

__all__ = [
    "rigid",
    "rigid_loop",
    "rigid_normals",
    "lbs",
    "lbs_loop",
    "lbs_normals",
    "lbs_normals_loop",
    "skin_normals",
    "blended_matrices",
    "vertex_normals",
    "BLOCK_SIZE",
]

#: At most this many vertices per block on the fast path; the gathered matrices of a block, (b, k, 12)
#: float64, stay under 1 MB (2048 vertices with 4 influences).
BLOCK_SIZE = 8192
#: Below this many vertices a second thread costs more than it saves.
_THREAD_MIN = 131072
_pool: ThreadPoolExecutor | None = None


def _threads() -> int:
    return 2 if (os.cpu_count() or 1) >= 2 else 1


def _executor() -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=_threads(), thread_name_prefix="coursekit-skin")
    return _pool


# --------------------------------------------------------------------------------------------------
# rigid bind
# --------------------------------------------------------------------------------------------------


def rigid(vertices: ArrayLike, joint: ArrayLike, skin: ArrayLike) -> np.ndarray:
    r"""Rigid bind: every vertex follows one joint, :math:`v' = S_n v`.

    Parameters
    ----------
    vertices : (v, 3) float
        Bind-pose positions.
    joint : (v,) int
        The joint (index into ``skin``) that moves each vertex.
    skin : (j, 4, 4) float
        Skinning matrices :math:`S = K B`.

    Returns
    -------
    skinned : (v, 3) float

    Raises
    ------
    SkinError
        If ``skin`` is not ``(j, 4, 4)`` or not finite (a single matrix too: pass ``skin[None]``).
    MatrixError
        If a skin matrix's last row is not ``(0, 0, 0, 1)``.
    WeightsError
        If a joint index is out of range or ``joint`` has the wrong length, naming the vertex.
    ShapeError
        If ``vertices`` is not ``(v, 3)`` or not finite.
    """
    V, J, _, S = check_skin_inputs(vertices, joint, None, skin)
    J = J[:, 0]
    out = np.empty_like(V)
    A = S[:, :3, :]
    for s in range(0, len(V), BLOCK_SIZE):
        e = min(s + BLOCK_SIZE, len(V))
        M = A[J[s:e]]
        np.einsum("bij,bj->bi", M[:, :, :3], V[s:e], out=out[s:e])
        out[s:e] += M[:, :, 3]
    return out


def rigid_loop(vertices: ArrayLike, joint: ArrayLike, skin: ArrayLike) -> np.ndarray:
    """The rigid bind one vertex at a time, as on the slides (for reading; :func:`rigid` is the fast one)."""
    V, J, _, S = check_skin_inputs(vertices, joint, None, skin)
    J = J[:, 0]
    out = np.empty_like(V)
    for v in range(len(V)):
        n = J[v]                                # the one joint influencing vertex v
        p = np.append(V[v], 1.0)                # a point: homogeneous w = 1
        out[v] = (S[n] @ p)[:3]                 # v' = S_n v
    return out


def _inverse_transpose_apply(A: np.ndarray, N: np.ndarray) -> np.ndarray:
    r"""Rows :math:`A^{-\top} n`, normalized, for (b, 3, 3) A and (b, 3) n, via the cofactor matrix.

    :math:`A^{-\top} = \operatorname{cof}(A) / \det A` with the columns of :math:`\operatorname{cof}(A)`
    the cross products of A's columns: no inverse is formed, so a singular blend gives a zero normal
    instead of infinities.
    """
    c0, c1, c2 = A[:, :, 0], A[:, :, 1], A[:, :, 2]
    out = (
        N[:, 0:1] * np.cross(c1, c2)
        + N[:, 1:2] * np.cross(c2, c0)
        + N[:, 2:3] * np.cross(c0, c1)
    )
    det = np.einsum("bi,bi->b", c0, np.cross(c1, c2))
    out *= np.where(det < 0, -1.0, 1.0)[:, None]  # a mirror flips the cofactor's sign
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(length > 0, length, 1.0)


def rigid_normals(normals: ArrayLike, joint: ArrayLike, skin: ArrayLike) -> np.ndarray:
    r"""Normals of a rigid bind: :math:`n' = A_n^{-\top} n / \lVert A_n^{-\top} n \rVert`, A the 3x3 block of :math:`S_n`.

    Parameters
    ----------
    normals : (v, 3) float
    joint : (v,) int
    skin : (j, 4, 4) float

    Returns
    -------
    normals : (v, 3) float
        Unit length (a zero input normal stays zero).
    """
    N, J, _, S = check_skin_inputs(normals, joint, None, skin, name="normals")
    return _inverse_transpose_apply(S[J[:, 0], :3, :3], N)


# --------------------------------------------------------------------------------------------------
# weighted bind: the skinning equation
# --------------------------------------------------------------------------------------------------


def _block_rows(k: int) -> int:
    """Vertices per block so that the gathered (b, k, 12) matrices stay near 0.75 MB (in L2: measured
    faster than bigger blocks, 2048 vertices with 4 influences)."""
    return max(256, min(BLOCK_SIZE, (3 << 18) // (96 * max(k, 1))))


def _blend_block(S12: np.ndarray, J: np.ndarray, W: np.ndarray, G: np.ndarray) -> np.ndarray:
    r"""The blended 3x4 matrix of each vertex of a block, :math:`M_v = \sum_i w_{v,i} S_{n_{v,i}}`, as (b, 3, 4).

    One gather of every influence's matrix into G (b, k, 12), then the weighted sum over k as a stack of
    (1, k) @ (k, 12) products, which numpy runs in one C loop.
    """
    b, k = J.shape
    g = G[:b, :k]
    # mode="clip" skips numpy's bounds check; the indices were checked up front (or trusted)
    np.take(S12, J, axis=0, out=g, mode="clip")
    a = np.matmul(W[:, None, :], g)
    return a.reshape(b, 3, 4)


def _bad_index(jb: np.ndarray, j: int, offset: int) -> NoReturn:
    bad = (jb < 0) | (jb >= j)
    v = int(np.flatnonzero(bad.any(axis=1))[0])
    raise WeightsError(
        f"vertex {offset + v}: joint index {int(jb[v][bad[v]][0])} is out of range for {j} skin matrices; use 0..{j - 1}"
    )


def _lbs_range_numpy(V: np.ndarray, J: np.ndarray, W: np.ndarray, S12: np.ndarray, out: np.ndarray, start: int, stop: int) -> None:
    rows = _block_rows(J.shape[1])
    G = np.empty((rows, J.shape[1], 12))
    for s in range(start, stop, rows):
        e = min(s + rows, stop)
        if J[s:e].min() < 0 or J[s:e].max() >= S12.shape[0]:
            _bad_index(J[s:e], S12.shape[0], s)
        M = _blend_block(S12, J[s:e], W[s:e], G)
        o = out[s:e]
        np.einsum("bij,bj->bi", M[:, :, :3], V[s:e], out=o)
        o += M[:, :, 3]


# The sparse kernels of scipy (C++, they release the GIL): y += A x for a CSR matrix A, for one or
# several right-hand sides. Used through their low-level entry points so that no matrix object is
# built per block; if this scipy lacks them, the numpy path above does the same work. Imported on
# first use: scipy.sparse takes 0.2-1.5 s to import (scipy 1.17 clones numpy's namespace, which loads
# numpy.f2py, numpy.testing and numpy.ma), which every `import coursekit.data` would pay, and every
# grading sandbox with it.
_kernels: list[tuple[Any, Any] | None] = []


def _sparse_kernels() -> tuple[Any, Any] | None:
    """``(csr_matvec, csr_matvecs)`` of scipy, or None where this scipy lacks them."""
    if not _kernels:
        try:
            from scipy.sparse import _sparsetools as st

            _kernels.append((st.csr_matvec, st.csr_matvecs))
        except Exception:  # pragma: no cover - a scipy without the private module
            _kernels.append(None)
    return _kernels[0]


_SPARSE_ROWS = 4096
_sparse_index_cache: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _sparse_indices(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row pointers of the (b x j) weight matrix (k entries a row), and the block-diagonal structure of
    the per-vertex 3x4 matrices (row 3 v + r: columns 1 + 3 v + c for x, y, z and column 0, which holds
    the constant 1 of the homogeneous point); computed once per k."""
    if k not in _sparse_index_cache:
        b = _SPARSE_ROWS
        weight_ptr = np.arange(0, k * b + 1, k, dtype=np.intp)
        final_ptr = np.arange(0, 12 * b + 1, 4, dtype=np.intp)
        cols = np.empty((b, 3, 4), dtype=np.intp)
        cols[:, :, :3] = 1 + 3 * np.arange(b, dtype=np.intp)[:, None, None] + np.arange(3, dtype=np.intp)
        cols[:, :, 3] = 0
        _sparse_index_cache[k] = (weight_ptr, final_ptr, cols.ravel())
    return _sparse_index_cache[k]


def _lbs_range_sparse(V: np.ndarray, J: np.ndarray, W: np.ndarray, S12: np.ndarray, out: np.ndarray, start: int, stop: int) -> None:
    r"""The skinning equation as two sparse products per block of b vertices.

    1. blend: the b x j matrix of weights (row v holds :math:`w_{v,i}` in column :math:`n_{v,i}`) times the
       j x 12 skin matrices gives every vertex's blended 3x4 matrix :math:`M_v` -- the joint indices and
       weights themselves are the matrix's column indices and values, so nothing is copied;
    2. apply: the block-diagonal 3b x (1 + 3b) matrix of the :math:`M_v` times (1, x_0, y_0, z_0, x_1, ...),
       the block's vertices behind one shared homogeneous 1.
    """
    kernels = _sparse_kernels()
    if kernels is None:  # pragma: no cover - a scipy without the private module
        _lbs_range_numpy(V, J, W, S12, out, start, stop)
        return
    csr_matvec, csr_matvecs = kernels
    k = J.shape[1]
    j = S12.shape[0]
    weight_ptr, final_ptr, final_idx = _sparse_indices(k)
    x = S12.ravel()
    M = np.empty((_SPARSE_ROWS, 12))
    point = np.empty(1 + 3 * _SPARSE_ROWS)
    point[0] = 1.0
    for s in range(start, stop, _SPARSE_ROWS):
        e = min(s + _SPARSE_ROWS, stop)
        b = e - s
        jb = J[s:e]
        if jb.min() < 0 or jb.max() >= j:  # the C kernel would read outside the skin: never let it
            _bad_index(jb, j, s)
        m = M[:b]
        m.fill(0.0)
        csr_matvecs(b, j, 12, weight_ptr[: b + 1], jb.ravel(), W[s:e].ravel(), x, m.ravel())
        point[1 : 1 + 3 * b] = V[s:e].ravel()
        o = out[s:e]
        o.fill(0.0)
        csr_matvec(3 * b, 1 + 3 * b, final_ptr[: 3 * b + 1], final_idx[: 12 * b], m.ravel(), point[: 1 + 3 * b], o.ravel())


def _lbs_range(V: np.ndarray, J: np.ndarray, W: np.ndarray, S12: np.ndarray, out: np.ndarray, start: int, stop: int) -> None:
    if _sparse_kernels() is not None:
        _lbs_range_sparse(V, J, W, S12, out, start, stop)
    else:  # pragma: no cover
        _lbs_range_numpy(V, J, W, S12, out, start, stop)


def lbs(
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    validate: bool = True,
    compiled: bool | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    r"""Linear blend skinning, the skinning equation :math:`v' = \sum_{0 \le i < k} w_i\, S_{n_i}\, v`.

    Computed as the blended matrix :math:`M_v = \sum_i w_i S_{n_i}` applied to v (the same sum, fewer
    products), in blocks of 4096 vertices: the blend is the sparse product of the vertices' weights
    (the joint indices are its column indices) with the skin matrices, the application a block-diagonal
    sparse product, both in scipy's C++ kernels, with no temporary above 0.4 MB per block; meshes of
    more than 131072 vertices are split over two threads. (Where scipy lacks those kernels, a numpy
    path does the same: gather, a stack of small matmuls, einsum.)

    Parameters
    ----------
    vertices : (v, 3) float
        Bind-pose positions.
    joints : (v, k) int
        Joint index of each influence (into ``skin``); any k >= 1, 4 in real-time engines.
    weights : (v, k) float
        Influence strengths; each row sums to 1.
    skin : (j, 4, 4) float
        Skinning matrices :math:`S = K B`.
    normalize : bool
        Rescale weight rows to sum to 1 instead of rejecting them.
    atol : float
        Tolerance on the weight sums.
    validate : bool
        Check the influences (once per call, O(v k)). Pass False in a frame loop once they have been
        checked with :func:`~coursekit.skinning.validate_weights`; shapes are still checked.
    compiled : bool, optional
        Run the compiled kernel (:func:`coursekit.skinning.compiled.lbs_compiled`, equal to this path to
        1e-12 relative). ``None`` (default): when numba is installed and the mesh has at least
        :data:`~coursekit.skinning.compiled.COMPILED_MIN_VERTICES` vertices. ``False``: always numpy and
        scipy, the reference. ``True``: always compiled (:class:`~coursekit.errors.BackendError` without numba).
    out : (v, 3) float64 array, optional
        Write the result here (C-ordered, not sharing memory with the inputs), as a frame loop reuses
        one vertex buffer; default a new array.

    Returns
    -------
    skinned : (v, 3) float
        ``out`` when it was given.

    Raises
    ------
    WeightsError
        Joint index out of range, weights NaN, negative, of the wrong shape, or not summing to 1
        (unless ``normalize=True``), naming the vertex.
    SkinError
        ``skin`` not ``(j, 4, 4)`` or not finite (a single matrix too: pass ``skin[None]``).
    MatrixError
        A skin matrix whose last row is not ``(0, 0, 0, 1)``.
    ShapeError
        ``vertices`` not ``(v, 3)`` or not finite.
    """
    if compiled is not False:
        from . import compiled as compiled_path  # numba loads only when the compiled path runs

        if compiled or compiled_path.worth_compiling(vertices):
            return compiled_path.lbs_compiled(vertices, joints, weights, skin, normalize=normalize, atol=atol,
                                              validate=validate, out=out)
    V, J, W, S = check_skin_inputs(vertices, joints, weights, skin, normalize=normalize, atol=atol, validate=validate)
    J = np.ascontiguousarray(J, dtype=np.intp)  # the kernels' index type: no cast per block
    W = np.ascontiguousarray(W, dtype=np.float64)
    V = np.ascontiguousarray(V)
    S12 = np.ascontiguousarray(S[:, :3, :].reshape(-1, 12))
    out = output_buffer(out, V, vertices=V, joints=J, weights=W)
    n = len(V)
    threads = _threads()
    if n < _THREAD_MIN or threads == 1:
        _lbs_range(V, J, W, S12, out, 0, n)
    else:
        # split on block boundaries, one contiguous range per thread
        rows = _SPARSE_ROWS
        per = -(-n // (threads * rows)) * rows
        futures = [
            _executor().submit(_lbs_range, V, J, W, S12, out, s, min(s + per, n)) for s in range(0, n, per)
        ]
        for f in futures:
            f.result()
    return out


def lbs_loop(
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
) -> np.ndarray:
    """The skinning equation one vertex and one influence at a time, as on the slides (for reading).

    Same parameters and checks as :func:`lbs`, which the tests hold equal to this.
    """
    V, J, W, S = check_skin_inputs(vertices, joints, weights, skin, normalize=normalize, atol=atol)
    out = np.zeros_like(V)
    for v in range(len(V)):
        p = np.append(V[v], 1.0)                    # a point: homogeneous w = 1
        total = np.zeros(4)
        for i in range(J.shape[1]):                 # influence i of vertex v
            total += W[v, i] * (S[J[v, i]] @ p)     # w_i S_{n_i} v
        out[v] = total[:3]
    return out


def blended_matrices(
    joints: ArrayLike, weights: ArrayLike | None, skin: ArrayLike, *, normalize: bool = False, atol: float = WEIGHT_SUM_ATOL
) -> np.ndarray:
    r"""Each vertex's blended matrix :math:`M_v = \sum_i w_i S_{n_i}`, so that :func:`lbs` is :math:`v' = M_v v`.

    Parameters
    ----------
    joints : (v, k) int
    weights : (v, k) float
    skin : (j, 4, 4) float

    Returns
    -------
    M : (v, 4, 4) float
        16 floats per vertex: for teaching and for small meshes (:func:`lbs` never forms these).
    """
    S = check_skin(skin)
    J, W = check_influences(joints, weights, len(S), np.shape(joints)[0] if np.ndim(joints) else 0, normalize=normalize, atol=atol)
    return np.einsum("vk,vkij->vij", W, S[J])


def lbs_normals(
    normals: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    validate: bool = True,
) -> np.ndarray:
    r"""Skinned normals: the inverse transpose of each vertex's blended 3x3 block, renormalized.

    .. math:: A_v = \sum_i w_i\, S_{n_i}[0{:}3, 0{:}3], \qquad n' = \frac{A_v^{-\top} n}{\lVert A_v^{-\top} n \rVert}

    A normal is a direction (no translation). Tangents, which lie in the surface, move with
    :math:`A_v` itself; the inverse transpose keeps :math:`n' \cdot (A_v t) = n \cdot t = 0`.

    Parameters
    ----------
    normals : (v, 3) float
    joints : (v, k) int
    weights : (v, k) float
    skin : (j, 4, 4) float

    Returns
    -------
    normals : (v, 3) float
        Unit length (a zero normal, or a vertex whose blended matrix is singular, gives zero).
    """
    N, J, W, S = check_skin_inputs(normals, joints, weights, skin, name="normals", normalize=normalize, atol=atol, validate=validate)
    if not validate and J.size and (J.min() < 0 or J.max() >= S.shape[0]):
        _bad_index(np.asarray(J).reshape(len(J), -1), S.shape[0], 0)
    S12 = np.ascontiguousarray(S[:, :3, :].reshape(-1, 12))
    out = np.empty_like(N)
    rows = _block_rows(J.shape[1])
    G = np.empty((rows, J.shape[1], 12))
    for s in range(0, len(N), rows):
        e = min(s + rows, len(N))
        M = _blend_block(S12, J[s:e].astype(np.intp, copy=False), W[s:e], G)
        out[s:e] = _inverse_transpose_apply(M[:, :, :3], N[s:e])
    return out


#: The generic name: normals of a weighted bind (a rigid bind is the case k = 1).
skin_normals = lbs_normals


def lbs_normals_loop(
    normals: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
) -> np.ndarray:
    """:func:`lbs_normals` one vertex at a time, with an explicit inverse (for reading)."""
    N, J, W, S = check_skin_inputs(normals, joints, weights, skin, name="normals", normalize=normalize, atol=atol)
    out = np.zeros_like(N)
    for v in range(len(N)):
        A = np.zeros((3, 3))
        for i in range(J.shape[1]):
            A += W[v, i] * S[J[v, i], :3, :3]       # blend the 3x3 blocks
        n = np.linalg.inv(A).T @ N[v]               # inverse transpose
        out[v] = n / np.linalg.norm(n)
    return out


def vertex_normals(positions: ArrayLike, faces: ArrayLike) -> np.ndarray:
    r"""Area-weighted vertex normals of a triangle mesh: the sum of the adjacent faces' :math:`(p_1 - p_0) \times (p_2 - p_0)`, normalized.

    Parameters
    ----------
    positions : (v, 3) float
    faces : (f, 3) int
        Counter-clockwise triangles seen from outside.

    Returns
    -------
    normals : (v, 3) float
        Unit length; zero for a vertex in no face.
    """
    P = check_points(positions, "positions")
    F = np.asarray(faces)
    if F.ndim != 2 or F.shape[1] != 3 or (F.size and not np.issubdtype(F.dtype, np.integer)):
        raise ShapeError(f"faces: expected (f, 3) integer vertex indices, got {F.shape} {F.dtype}")
    if F.size and (F.min() < 0 or F.max() >= len(P)):
        bad = int(np.flatnonzero((F < 0).any(1) | (F >= len(P)).any(1))[0])
        raise ShapeError(f"faces: face {bad} {F[bad].tolist()} has a vertex index outside 0..{len(P) - 1}")
    fn = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    out = np.zeros_like(P)
    for c in range(3):
        np.add.at(out, F[:, c], fn)
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(length > 0, length, 1.0)
