r"""The compiled CPU rung of skinning (chapter 10): LBS and DQS as numba kernels, one loop over vertices.

numpy's fast path (:func:`~coursekit.skinning.lbs`, :func:`~coursekit.skinning.dqs`) is batched: every
step reads and writes whole ``(v, ...)`` arrays, so a vertex's data crosses memory several times. The
kernels here are the slides' per-vertex loop itself, compiled by numba to machine code
(``njit(parallel=True)``, the outer loop a ``prange`` split over the cores): each vertex is read once,
blended in registers and written once, which brings LBS near the memory-bandwidth floor (96 bytes a
vertex with int32 joint indices: position in and out, four indices, four weights).

The kernels compute exactly what the numpy path computes, in the same order of influences:

- LBS, :math:`v' = \sum_i w_i S_{n_i} v` as the blended 3x4 matrix :math:`M_v = \sum_i w_i S_{n_i}`
  applied once;
- DQS with the sign check of :mod:`coursekit.skinning.dqs`: each influence flipped into the hemisphere of
  the vertex's **largest-weight** influence (the first on ties),
  :math:`\sigma_i = \operatorname{sign}(q_{n_i}\cdot q_p)`, the signs taken from the same ``(j, j)`` table
  of :math:`q_a\cdot q_b < 0` that numpy uses (so an orthogonal pair, a genuine tie, keeps the given sign
  on both paths); then Kavan's transform of the un-normalized blend,
  :math:`p' = p + \tfrac{2}{\lVert q\rVert^2}\bigl(\vec v\times(\vec v\times p + w p + \vec r) + w\vec r - r_w\vec v\bigr)`.

Inputs are checked once in Python by the shared contract (:mod:`~coursekit.skinning.contract`, the
same errors as every method), then handed to the kernel; the kernel still guards the joint range (with
``validate=False`` the influences are trusted) and a zero blend, and the error names the vertex.

numba is optional (and imported only when a kernel is first needed). Without it this module still imports; :func:`available` is False,
:func:`unavailable_reason` says why, and the functions raise :class:`~coursekit.errors.BackendError`.
Compiled code is cached on disk under ``coursekit.config.cache_dir() / "numba"``, so only the first
process ever pays the compilation (:func:`warm_up` reports how long it took).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, NoReturn

import numpy as np
from numpy.typing import ArrayLike

from ..errors import BackendError, DualQuaternionError, SkinError, WeightsError
from ..transforms import RIGID_ATOL
from .contract import check_influences, check_points, check_skin, output_buffer
from .weights import WEIGHT_SUM_ATOL

# numba is optional and slow to import (about a second): it is imported when a kernel is first needed,
# not with this module, so that the default lbs/dqs can look at a mesh's size without loading it.
numba: Any = None
prange = range  # numba.prange once numba is imported (the kernels' outer loop); plain range before
_IMPORT_ERROR: str | None = None
_import_tried = False


def _import_numba() -> Any:
    global numba, prange, _IMPORT_ERROR, _import_tried
    if not _import_tried:
        _import_tried = True
        try:
            import numba as nb

            numba, prange = nb, nb.prange
        except Exception as exc:  # ImportError, or llvmlite failing to load its shared library
            _IMPORT_ERROR = f"{type(exc).__name__}: {exc}"
    return numba


__all__ = [
    "available",
    "unavailable_reason",
    "require",
    "lbs_compiled",
    "dqs_compiled",
    "warm_up",
    "worth_compiling",
    "kernel_cache_dir",
    "COMPILED_MIN_VERTICES",
    "PARALLEL_MIN_VERTICES",
]

#: Meshes at least this big take the compiled path in :func:`~coursekit.skinning.lbs` and
#: :func:`~coursekit.skinning.dqs` when numba is installed; smaller ones stay on numpy, where the
#: kernel's thread start-up (and a first process's compilation) would cost more than it saves.
COMPILED_MIN_VERTICES = 65536

#: Below this many vertices a kernel runs on one thread: waking the others costs more than they save
#: (and on a machine shared with other work, a parallel loop waits for its slowest thread).
PARALLEL_MIN_VERTICES = 32768

#: Below ``1e-24`` the blended real part counts as zero, as in :mod:`coursekit.skinning.dqs`.
_ZERO_BLEND = 1e-24


def available() -> bool:
    """Whether the compiled rung can run here (numba imports; the first call imports it)."""
    return _import_numba() is not None


def unavailable_reason() -> str | None:
    """Why the compiled rung cannot run (``None`` when it can), with the fix."""
    if available():
        return None
    return f"the compiled rung is unavailable: numba is not installed (pip install numba); import failed with {_IMPORT_ERROR}"


def require() -> None:
    """Raise :class:`~coursekit.errors.BackendError` with :func:`unavailable_reason` unless numba is present."""
    reason = unavailable_reason()
    if reason is not None:
        raise BackendError(reason)


def worth_compiling(vertices: object) -> bool:
    """Whether the default :func:`~coursekit.skinning.lbs` / :func:`~coursekit.skinning.dqs` take the compiled
    path for these vertices: numba installed, and a ``(v, 3)`` array of at least :data:`COMPILED_MIN_VERTICES`."""
    shape: tuple[int, ...] = getattr(vertices, "shape", ())
    return len(shape) == 2 and shape[0] >= COMPILED_MIN_VERTICES and available()


# --------------------------------------------------------------------------------------------------
# the kernels: plain Python loops that numba compiles (prange is range when run uncompiled)
# --------------------------------------------------------------------------------------------------


def _lbs_kernel(
    V: np.ndarray, J: np.ndarray, W: np.ndarray, S12: np.ndarray, out: np.ndarray, check: bool, atol: float
) -> tuple[int, int, int]:  # pragma: no cover - compiled
    """``out[v] = M_v (V[v], 1)`` with ``M_v = sum_i W[v, i] S12[J[v, i]]``.

    Returns (indices out of range, vertices breaking the weight rules, vertices that may hold NaN or
    infinity); the rules, checked only with ``check``, are the contract's: every weight >= 0 (NaN
    fails) and the row sum within ``atol`` of 1. A vertex counts as non-finite when the sum of its
    coordinates' magnitudes is not below infinity (NaN and infinity always; a sum that overflows
    too, which the caller's exact check then clears).
    """
    n, k = J.shape
    j = S12.shape[0]
    bad = 0
    unfit = 0
    nonfinite = 0
    for v in prange(n):
        m0 = m1 = m2 = m3 = m4 = m5 = m6 = m7 = m8 = m9 = m10 = m11 = 0.0
        total = 0.0
        negative = 0
        for i in range(k):
            b = J[v, i]
            if b < 0 or b >= j:
                bad += 1
                continue
            w = W[v, i]
            total += w
            negative += int(not w >= 0.0)
            m0 += w * S12[b, 0]
            m1 += w * S12[b, 1]
            m2 += w * S12[b, 2]
            m3 += w * S12[b, 3]
            m4 += w * S12[b, 4]
            m5 += w * S12[b, 5]
            m6 += w * S12[b, 6]
            m7 += w * S12[b, 7]
            m8 += w * S12[b, 8]
            m9 += w * S12[b, 9]
            m10 += w * S12[b, 10]
            m11 += w * S12[b, 11]
        if check:
            unfit += int(negative > 0 or not abs(total - 1.0) <= atol)
        x, y, z = V[v, 0], V[v, 1], V[v, 2]
        nonfinite += int(not abs(x) + abs(y) + abs(z) < np.inf)
        out[v, 0] = m0 * x + m1 * y + m2 * z + m3
        out[v, 1] = m4 * x + m5 * y + m6 * z + m7
        out[v, 2] = m8 * x + m9 * y + m10 * z + m11
    return bad, unfit, nonfinite


def _dqs_kernel(
    V: np.ndarray, J: np.ndarray, W: np.ndarray, dq: np.ndarray, sign: np.ndarray, sign_check: bool,
    N: np.ndarray, out: np.ndarray, nout: np.ndarray, with_normals: bool, check: bool, atol: float,
) -> tuple[int, int, int]:  # pragma: no cover - compiled
    """DQS of every vertex; returns (indices out of range, vertices breaking the weight rules, zero blends).

    ``sign[p, b]`` is -1.0 where joint b's rotation lies in the other hemisphere from pivot p's, else 1.0.
    A vertex whose blend has a zero real part is written as NaN (the caller raises, naming the first).
    """
    n, k = J.shape
    j = dq.shape[0]
    bad = 0
    unfit = 0
    zero = 0
    for v in prange(n):
        p = J[v, 0]
        if sign_check:
            # the pivot: the first of the largest weights, in integer arithmetic rather than a branch
            # (random weights would mispredict it every other vertex, doubling the kernel's time)
            best = W[v, 0]
            for i in range(1, k):
                larger = int(W[v, i] > best)
                best = max(W[v, i], best)
                p = p + (J[v, i] - p) * larger
        p = min(max(p, 0), j - 1)  # an index out of range is counted below, where it is met again
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
        total = 0.0
        negative = 0
        for i in range(k):
            b = J[v, i]
            if b < 0 or b >= j:
                bad += 1
                continue
            total += W[v, i]
            negative += int(not W[v, i] >= 0.0)
            w = W[v, i] * sign[p, b] if sign_check else W[v, i]
            a0 += w * dq[b, 0]
            a1 += w * dq[b, 1]
            a2 += w * dq[b, 2]
            a3 += w * dq[b, 3]
            a4 += w * dq[b, 4]
            a5 += w * dq[b, 5]
            a6 += w * dq[b, 6]
            a7 += w * dq[b, 7]
        if check:
            unfit += int(negative > 0 or not abs(total - 1.0) <= atol)
        n2 = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3
        if n2 < _ZERO_BLEND:
            zero += 1
            out[v, 0] = out[v, 1] = out[v, 2] = np.nan
            continue
        s = 2.0 / n2
        px, py, pz = V[v, 0], V[v, 1], V[v, 2]
        # g = v x p + w p + r, then p' = p + s (v x g + w r - r_w v)
        gx = a2 * pz - a3 * py + a0 * px + a5
        gy = a3 * px - a1 * pz + a0 * py + a6
        gz = a1 * py - a2 * px + a0 * pz + a7
        out[v, 0] = px + s * (a2 * gz - a3 * gy + a0 * a5 - a4 * a1)
        out[v, 1] = py + s * (a3 * gx - a1 * gz + a0 * a6 - a4 * a2)
        out[v, 2] = pz + s * (a1 * gy - a2 * gx + a0 * a7 - a4 * a3)
        if with_normals:
            nx, ny, nz = N[v, 0], N[v, 1], N[v, 2]
            ux = a2 * nz - a3 * ny + a0 * nx
            uy = a3 * nx - a1 * nz + a0 * ny
            uz = a1 * ny - a2 * nx + a0 * nz
            nout[v, 0] = nx + s * (a2 * uz - a3 * uy)
            nout[v, 1] = ny + s * (a3 * ux - a1 * uz)
            nout[v, 2] = nz + s * (a1 * uy - a2 * ux)
    return bad, unfit, zero


# --------------------------------------------------------------------------------------------------
# compilation (once per process, from the disk cache after the first process)
# --------------------------------------------------------------------------------------------------

_compiled: dict[str, Any] = {}
_compile_lock = threading.Lock()
# numba's threading layers are not all safe to enter from two Python threads at once; the kernels use
# every core anyway, so callers take turns.
_run_lock = threading.Lock()


def kernel_cache_dir() -> str:
    """Where numba stores the compiled kernels: ``coursekit.config.cache_dir() / "numba"``."""
    from .. import config

    return str(config.cache_dir() / "numba")


def _kernel(name: str) -> Callable[..., Any]:
    require()
    assert numba is not None
    with _compile_lock:
        if not _compiled:
            kernels: dict[str, Callable[..., Any]] = {"lbs": _lbs_kernel, "dqs": _dqs_kernel}
            # numba fixes a function's cache folder when it is decorated: point it at coursekit's
            # cache for these kernels only, and leave the caller's setting as it was.
            settings: Any = numba.config
            old = settings.CACHE_DIR
            settings.CACHE_DIR = kernel_cache_dir()
            try:
                try:
                    made = {k: _jit(f, cache=True) for k, f in kernels.items()}
                except RuntimeError:  # "no locator available": no writable cache folder (a read-only sandbox)
                    made = {k: _jit(f, cache=False) for k, f in kernels.items()}
                _compile_vectorized(made["lbs"], _lbs_signatures())
                _compiled.update(made)
            finally:
                settings.CACHE_DIR = old
        return _compiled[name]


def _jit(kernel: Callable[..., Any], cache: bool) -> Any:
    # fastmath "contract" only lets LLVM fuse a multiply and an add into one FMA (one rounding instead
    # of two); no reassociation and no NaN assumptions, so the weight checks (``not w >= 0``) keep
    # their meaning and the sums stay in the numpy path's order.
    return numba.njit(parallel=True, cache=cache, nogil=True, error_model="numpy", fastmath={"contract"})(kernel)


def _lbs_signatures() -> list[Any]:
    """The LBS kernel's argument types as :func:`lbs_compiled` passes them: C-ordered arrays, int32 or int64 indices."""
    t = numba.types
    f2 = t.Array(t.float64, 2, "C")
    return [(f2, t.Array(ix, 2, "C"), f2, f2, f2, t.boolean, t.float64) for ix in (t.int32, t.int64)]


def _compile_vectorized(dispatcher: Any, signatures: list[Any]) -> None:
    r"""Compile (or load from the cache) ``dispatcher`` for ``signatures`` with LLVM's SLP vectorizer on.

    The LBS kernel's twelve accumulators :math:`m_c \mathrel{+}= w\,S_{n,c}` read twelve neighbouring
    doubles of one matrix row: the superword-level-parallelism pass turns them into vector loads and
    multiply-adds of 2 or 4 doubles (as the CPU prefers), about 1.4x fewer cycles a vertex than scalar code, which brings
    the kernel within 2x of the memory-bandwidth floor (``benchmarks/skinning.py --section ladder``).
    numba turns SLP off by default since LLVM has miscompiled other code with it (numba PR 8852), so it
    is switched on for this kernel alone: under numba's global compiler lock (no other function can
    compile meanwhile and inherit the setting), and the tests hold this kernel equal to the numpy path.
    Argument types other than ``signatures`` still compile on demand, without SLP.
    """
    from numba.core.compiler_lock import global_compiler_lock

    settings: Any = numba.config
    with global_compiler_lock:
        old = settings.SLP_VECTORIZE
        settings.SLP_VECTORIZE = 1
        try:
            for signature in signatures:
                dispatcher.compile(signature)
        finally:
            settings.SLP_VECTORIZE = old


def warm_up() -> dict[str, float]:
    """Compile (or load from the disk cache) both kernels for int32 and int64 indices; seconds per kernel.

    The first process on a machine pays numba's compilation (tens of seconds on a loaded 2-core
    machine); every later one loads the cached machine code instead, and its first kernel pays only
    numba's own start-up (its parallel runtime). A lesson calls this to show the difference.

    Returns
    -------
    seconds : dict
        ``{"lbs": t, "dqs": t}``, wall-clock seconds of the first call of each kernel in this process.
    """
    rng = np.random.default_rng(0)
    V = rng.normal(size=(8, 3))
    W = np.full((8, 2), 0.5)
    out = {}
    for name in ("lbs", "dqs"):
        t0 = time.perf_counter()
        for dtype in (np.int32, np.int64):
            J = np.zeros((8, 2), dtype=dtype)
            if name == "lbs":
                lbs_compiled(V, J, W, np.eye(4)[None])
            else:
                dqs_compiled(V, J, W, np.eye(4)[None], normals=V)
        out[name] = time.perf_counter() - t0
    return out


def _run(kernel: Callable[..., Any], vertices: int, *args: Any) -> Any:
    """Call a kernel, one caller at a time; meshes under :data:`PARALLEL_MIN_VERTICES` on one thread."""
    assert numba is not None
    with _run_lock:
        threads = numba.get_num_threads()
        if vertices < PARALLEL_MIN_VERTICES:
            numba.set_num_threads(1)
        try:
            return kernel(*args)
        finally:
            numba.set_num_threads(threads)


def _raise_bad_index(J: np.ndarray, j: int) -> NoReturn:
    bad = (J < 0) | (J >= j)
    v = int(np.flatnonzero(bad.any(axis=1))[0])
    raise WeightsError(f"vertex {v}: joint index {int(J[v][bad[v]][0])} is out of range for {j} skin matrices; use 0..{j - 1}")


def _index_array(J: np.ndarray) -> np.ndarray:
    # int32 and int64 each get their own compiled kernel; anything else is widened once
    if J.dtype in (np.int32, np.int64) and J.flags.c_contiguous:
        return J
    return np.ascontiguousarray(J, dtype=np.int64)


def _influences(
    joints: ArrayLike, weights: ArrayLike | None, joint_count: int, vertex_count: int,
    normalize: bool, atol: float, validate: bool,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Joint indices and weights for a kernel, and whether the kernel still has to check the weight rules.

    The common case, plain ``(v, k)`` integer indices and float64 weights to be validated, is left to the
    kernel: it checks the contract's rules (indices in range, weights >= 0, rows summing to 1 within
    ``atol``) in the pass that skins, where the weights are read anyway; on a million vertices the
    separate numpy passes of the check cost as much as the compiled skinning. Everything else (a rigid
    bind, ``normalize=True``, other shapes or dtypes) goes through the contract here.
    """
    if validate and not normalize and weights is not None:
        J, W = np.asarray(joints), np.asarray(weights)
        if (J.ndim == 2 and J.shape == W.shape and J.shape[0] == vertex_count and J.size
                and np.issubdtype(J.dtype, np.integer) and W.dtype == np.float64):
            return _index_array(J), np.ascontiguousarray(W), True
    J, W = check_influences(joints, weights, joint_count, vertex_count, normalize=normalize, atol=atol, validate=validate)
    return _index_array(J), np.ascontiguousarray(W, dtype=np.float64), False


def _recheck(
    joints: ArrayLike, weights: ArrayLike | None, J: np.ndarray, joint_count: int, fused: bool, atol: float
) -> tuple[np.ndarray, np.ndarray]:
    """After a kernel saw bad influences: raise the contract's own error for them (the same message as
    every method), or, if the contract passes them after all (a row sum within rounding of ``atol``),
    return them for a second run without the kernel's check."""
    if not fused:
        _raise_bad_index(J, joint_count)
    Jc, Wc = check_influences(joints, weights, joint_count, len(J), atol=atol)
    return _index_array(Jc), np.ascontiguousarray(Wc, dtype=np.float64)


def lbs_compiled(
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    validate: bool = True,
    out: np.ndarray | None = None,
) -> np.ndarray:
    r"""Linear blend skinning by the compiled kernel: :math:`v' = \bigl(\sum_i w_i S_{n_i}\bigr) v`, one pass over the vertices.

    Same parameters, checks, errors and result as :func:`~coursekit.skinning.lbs` (the tests hold the two
    equal to 1e-12 relative); the joint indices may be int32 (16 bytes a vertex less to read) or int64.

    Parameters
    ----------
    vertices : (v, 3) float
    joints : (v, k) int
    weights : (v, k) float
    skin : (j, 4, 4) float
    normalize, atol, validate, out
        As for :func:`~coursekit.skinning.lbs`.

    Returns
    -------
    skinned : (v, 3) float64
        ``out`` when it was given.

    Raises
    ------
    BackendError
        numba is not installed.
    WeightsError, SkinError, MatrixError, ShapeError
        As :func:`~coursekit.skinning.lbs`.
    """
    kernel = _kernel("lbs")
    S = check_skin(skin)
    # finiteness is checked in the kernel's own pass: a separate np.isfinite pass costs a third of the
    # kernel's time at a million vertices
    V = np.ascontiguousarray(check_points(vertices, finite=False))
    J, W, fused = _influences(joints, weights, len(S), len(V), normalize, atol, validate)
    S12 = np.ascontiguousarray(S[:, :3, :].reshape(-1, 12))
    out = output_buffer(out, V, vertices=V, joints=J, weights=W)
    bad, unfit, nonfinite = _run(kernel, len(V), V, J, W, S12, out, fused, atol)
    if nonfinite:
        check_points(V)  # raises, naming the first vertex with NaN or infinity (or finds none: an overflowed sum)
    if bad or unfit:
        J, W = _recheck(joints, weights, J, len(S), fused, atol)
        _run(kernel, len(V), V, J, W, S12, out, False, atol)
    return out


def dqs_compiled(
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike | None,
    skin: ArrayLike,
    *,
    normals: ArrayLike | None = None,
    normalize: bool = False,
    atol: float = WEIGHT_SUM_ATOL,
    rigid_atol: float = RIGID_ATOL,
    sign_check: bool = True,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    r"""Dual quaternion skinning by the compiled kernel, with the sign check of :func:`~coursekit.skinning.dqs`.

    .. math::

        \hat Q_v = \frac{\sum_i \sigma_i w_i \hat Q_{n_i}}{\lVert\sum_i \sigma_i w_i q_{n_i}\rVert},\quad
        \sigma_i = \operatorname{sign}(q_{n_i}\cdot q_p),\quad v' = \operatorname{dqTransform}(\hat Q_v, v),

    :math:`p` the vertex's largest-weight influence (the first on ties). Same parameters, checks, errors
    and result as :func:`~coursekit.skinning.dqs` (the tests hold the two equal to 1e-12 relative), for
    rigid skins: scale and shear (``scale="two_phase"``) stay on the numpy path.

    Parameters
    ----------
    vertices : (v, 3) float
    joints : (v, k) int
    weights : (v, k) float
    skin : (j, 4, 4) float or (j, 8) float
        Rigid skinning matrices or their unit dual quaternions.
    normals : (v, 3) float, optional
        Bind-pose normals; if given, ``(positions, normals)`` is returned.
    normalize, rigid_atol, sign_check
        As for :func:`~coursekit.skinning.dqs`.
    atol : float
        Tolerance on the weight sums.

    Returns
    -------
    positions : (v, 3) float64
    normals : (v, 3) float64
        Only when ``normals`` was given.

    Raises
    ------
    BackendError
        numba is not installed.
    MatrixError
        A skin matrix with scale or shear (use :func:`~coursekit.skinning.dqs` with ``scale="two_phase"``).
    DualQuaternionError
        A vertex whose sign-checked blend has a zero real part, naming it.
    WeightsError, SkinError, ShapeError
        As :func:`~coursekit.skinning.dqs`.
    """
    from .dqs import skin_dual_quaternions

    kernel = _kernel("dqs")
    S = check_skin(skin, dual_quaternions=True)
    p = np.ascontiguousarray(check_points(vertices))
    J, W, fused = _influences(joints, weights, len(S), len(p), normalize, atol, True)
    dq, _ = skin_dual_quaternions(S, "error", rigid_atol)
    n = None if normals is None else np.ascontiguousarray(check_points(normals, "normals"))
    if n is not None and len(n) != len(p):
        raise SkinError(f"normals: {len(n)} normals for {len(p)} vertices; give one per vertex")
    dq = np.ascontiguousarray(dq)
    # the same expression as numpy's sign table, so that the two paths break a tie (q_a . q_b = 0) alike
    sign = np.where(dq[:, :4] @ dq[:, :4].T < 0.0, -1.0, 1.0)
    out = np.empty_like(p)
    nout = np.empty_like(p) if n is not None else out
    args = (dq, sign, bool(sign_check), p if n is None else n, out, nout, n is not None)
    bad, unfit, zero = _run(kernel, len(p), p, J, W, *args, fused, atol)
    if bad or unfit:
        J, W = _recheck(joints, weights, J, len(dq), fused, atol)
        bad, unfit, zero = _run(kernel, len(p), p, J, W, *args, False, atol)
    if zero:
        v = int(np.flatnonzero(np.isnan(out[:, 0]))[0])
        raise DualQuaternionError(
            f"vertex {v}: the blended dual quaternion has a zero real part (its influences cancel); check its weights"
        )
    return out if n is None else (out, nout)
