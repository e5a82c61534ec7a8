r"""Chapter 10's ladder: the same skinning on each rung (plain Python, numpy, numba, the GPU), timed.

- :func:`big_mesh`: a character's mesh repeated and jittered up to any vertex count (the influences
  repeat with it), so the rungs are timed on real skinning data at 10k, 100k and 1M vertices;
- :func:`rungs`: each rung of the ladder for ``"lbs"`` or ``"dqs"``, with whether it can run here and,
  when not, why (:func:`coursekit.skinning.compiled.unavailable_reason`,
  :func:`coursekit.gpu.unavailable_reason`);
- :func:`measure_ladder`: every rung at every size, its result checked against numpy's, the plain
  Python loop timed on a small mesh only and extrapolated (it is linear in the vertex count);
- :func:`copy_bandwidth` and :func:`floor_seconds`: the memory-bandwidth floor. LBS must at least read
  each vertex's position (24 bytes), four int32 joint indices (16) and four float64 weights (32), and
  write the result (24): :data:`FLOOR_BYTES` = 96 bytes a vertex, at the bandwidth a numpy copy reaches.

.. math:: t_{floor}(v) = \frac{96\,v}{\text{copy bandwidth}}

- :func:`conclusion`: the lesson's conclusion, written from the measured rows;
- :func:`compile_times`: numba's first call in this process and in a fresh one (which loads the disk
  cache); :func:`kernel_source`: the Python source numba compiles.

Timing is wall-clock, best of ``repeat`` runs measured round-robin (a busy machine slows all rungs
alike); nothing here asserts a time.
"""

from __future__ import annotations

import inspect
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SkinError
from .contract import check_influences, check_points
from .dqs import dqs, dqs_loop
from .linear import lbs, lbs_loop

__all__ = [
    "FLOOR_BYTES",
    "RUNGS",
    "Rung",
    "Timing",
    "big_mesh",
    "rungs",
    "copy_bandwidth",
    "floor_seconds",
    "measure_ladder",
    "conclusion",
    "compile_times",
    "kernel_source",
]

#: Bytes one LBS vertex must move a frame: position in and out (2 x 24), four int32 indices (16), four
#: float64 weights (32).
FLOOR_BYTES = 96
#: The rungs, bottom to top.
RUNGS = ("python", "numpy", "numba", "gpu")
_METHODS = ("lbs", "dqs")


@dataclass(frozen=True)
class Rung:
    """One rung of the ladder for one method.

    Attributes
    ----------
    name : {"python", "numpy", "numba", "gpu"}
    method : {"lbs", "dqs"}
    reason : str or None
        Why this rung cannot run here (``None``: it can), with the fix.
    """

    name: str
    method: str
    reason: str | None

    @property
    def available(self) -> bool:
        return self.reason is None


@dataclass(frozen=True)
class Timing:
    """One rung at one size.

    Attributes
    ----------
    rung, method : str
    vertices : int
    seconds : float
        Best wall-clock seconds of one frame (NaN when the rung is unavailable).
    measured_vertices : int
        The size actually timed: smaller than ``vertices`` for the plain Python loop, whose time is
        then extrapolated linearly.
    error : float
        Largest distance from numpy's result on the measured mesh (NaN when unavailable).
    reason : str or None
        Why the rung did not run.
    """

    rung: str
    method: str
    vertices: int
    seconds: float
    measured_vertices: int
    error: float
    reason: str | None = None

    @property
    def per_vertex(self) -> float:
        """Seconds per vertex."""
        return self.seconds / self.vertices

    @property
    def extrapolated(self) -> bool:
        return self.measured_vertices != self.vertices


def big_mesh(
    vertices: ArrayLike, joints: ArrayLike, weights: ArrayLike, count: int, *, jitter: float = 1e-3, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A mesh of ``count`` vertices: the given one repeated (cut to length), each copy jittered.

    Parameters
    ----------
    vertices : (v, 3) float
    joints : (v, k) int
    weights : (v, k) float
    count : int
        Vertices wanted, >= 1.
    jitter : float
        Standard deviation of the Gaussian noise added to the copies' positions, as a fraction of the
        mesh's bounding-box diagonal (the influences are copied as they are).
    seed : int

    Returns
    -------
    vertices : (count, 3) float64
    joints : (count, k) int32
        int32, as a GPU vertex buffer (and a loaded mesh) keeps them.
    weights : (count, k) float64
    """
    V = check_points(vertices)
    J, W = check_influences(joints, weights, int(np.max(joints)) + 1 if np.size(joints) else 1, len(V))
    count = int(count)
    if count < 1 or len(V) == 0:
        raise SkinError(f"count={count} with {len(V)} vertices: give a non-empty mesh and count >= 1")
    take = np.arange(count) % len(V)
    diag = float(np.linalg.norm(np.ptp(V, axis=0))) or 1.0
    noise = np.random.default_rng(seed).normal(scale=jitter * diag, size=(count, 3))
    noise[: len(V)] = 0.0  # the first copy is the character itself
    return V[take] + noise, J[take].astype(np.int32), W[take]


def _gpu_reason() -> str | None:
    try:
        from .. import gpu
    except Exception as exc:  # noqa: BLE001 - the package imports without the GPU rung
        return f"the GPU rung is unavailable: coursekit.gpu cannot be imported ({type(exc).__name__}: {exc})"
    return gpu.unavailable_reason()


def _numba_reason() -> str | None:
    from . import compiled

    return compiled.unavailable_reason()


def rungs(method: str) -> list[Rung]:
    """The ladder's rungs for ``"lbs"`` or ``"dqs"``, bottom to top, each saying whether it runs here."""
    if method not in _METHODS:
        raise SkinError(f"method={method!r}: the ladder has {', '.join(map(repr, _METHODS))}")
    return [Rung("python", method, None), Rung("numpy", method, None), Rung("numba", method, _numba_reason()),
            Rung("gpu", method, _gpu_reason())]


def copy_bandwidth(nbytes: int = 64 << 20, repeat: int = 5) -> float:
    """Bytes per second a numpy copy moves (read + write) between two preallocated arrays.

    Parameters
    ----------
    nbytes : int
        Size of the array copied (larger than the caches, so that memory is what is measured).
    repeat : int
        Best of this many copies.
    """
    src = np.ones(max(1, int(nbytes) // 8))
    dst = np.empty_like(src)
    np.copyto(dst, src)
    best = np.inf
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        best = min(best, time.perf_counter() - t0)
    return 2 * src.nbytes / best


def floor_seconds(vertices: int | np.ndarray, bandwidth: float) -> np.ndarray | float:
    """Seconds :data:`FLOOR_BYTES` a vertex take at ``bandwidth`` bytes per second."""
    return FLOOR_BYTES * np.asarray(vertices, dtype=float) / float(bandwidth)


def _frame(rung: str, method: str, V: np.ndarray, J: np.ndarray, W: np.ndarray, S: np.ndarray) -> Callable[[], Any]:
    """One frame of ``method`` on ``rung``, a function of nothing (the GPU keeps the mesh in its buffers)."""
    if rung == "python":
        loop = lbs_loop if method == "lbs" else dqs_loop
        return lambda: loop(V, J, W, S)
    # LBS writes into one vertex buffer kept from frame to frame, as an engine does (the floor, like the
    # copy it is measured by, counts bytes moved, not page faults of a new array)
    if rung == "numpy":
        if method == "lbs":
            buffer = np.empty((len(V), 3))
            return lambda: lbs(V, J, W, S, compiled=False, out=buffer)
        return lambda: dqs(V, J, W, S, compiled=False)
    if rung == "numba":
        from . import compiled

        if method == "lbs":
            buffer = np.empty((len(V), 3))
            return lambda: compiled.lbs_compiled(V, J, W, S, out=buffer)
        return lambda: compiled.dqs_compiled(V, J, W, S)
    from .. import gpu

    skinner = gpu.GPUSkinner(method, V, J, W, len(S))
    return lambda: skinner.skin(S)


def _best(fns: dict[str, Callable[[], Any]], repeat: int) -> dict[str, float]:
    best = {k: np.inf for k in fns}
    for _ in range(max(1, repeat)):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def measure_ladder(
    vertices: ArrayLike,
    joints: ArrayLike,
    weights: ArrayLike,
    skin: ArrayLike,
    sizes: tuple[int, ...] = (10_000, 100_000, 1_000_000),
    *,
    methods: tuple[str, ...] = _METHODS,
    repeat: int = 3,
    python_vertices: int = 2000,
) -> list[Timing]:
    """Time every rung of the ladder at every size, each result checked against numpy's.

    Parameters
    ----------
    vertices, joints, weights
        The character's mesh; :func:`big_mesh` makes each size from it.
    skin : (j, 4, 4) float
        One frame's skinning matrices :math:`S = K B` (rigid, for DQS).
    sizes : tuple of int
        Vertex counts.
    methods : tuple of {"lbs", "dqs"}
    repeat : int
        Best of this many frames per rung and size (after one untimed frame).
    python_vertices : int
        The plain Python loop runs on this many vertices only; its time is scaled to each size (and,
        when they are all the character's own, measured once for all sizes).

    Returns
    -------
    list of Timing
        By method, then size, then rung (:data:`RUNGS` order), unavailable rungs included with their reason.

    Raises
    ------
    SkinError
        A rung's result differs from numpy's by more than its precision allows (float32 on the GPU:
        :data:`coursekit.gpu.GPU_RTOL` of the bounding-box diagonal; 1e-9 otherwise): a bug, not noise.
    """
    S = np.asarray(skin, dtype=float)
    rows: list[Timing] = []
    for method in methods:
        ladder = rungs(method)
        loop_time: dict[int, tuple[float, float]] = {}  # the loop's small mesh, timed once a method
        for n in sizes:
            V, J, W = big_mesh(vertices, joints, weights, n)
            reference = (lbs if method == "lbs" else dqs)(V, J, W, S, compiled=False)
            diag = float(np.linalg.norm(np.ptp(reference, axis=0))) or 1.0
            small = min(int(python_vertices), n)
            fns: dict[str, Callable[[], Any]] = {}
            for r in ladder:
                if r.available and not (r.name == "python" and small in loop_time):
                    args = (V[:small], J[:small], W[:small]) if r.name == "python" else (V, J, W)
                    fns[r.name] = _frame(r.name, method, *args, S)
            errors = {}
            for name, f in fns.items():  # the untimed first frame, checked
                m = small if name == "python" else n
                errors[name] = float(np.abs(f() - reference[:m]).max())
                tol = (1e-5 if name == "gpu" else 1e-9) * diag
                if errors[name] > tol:
                    raise SkinError(f"{method} on the {name} rung is {errors[name]:.3g} from numpy's (allowed {tol:.3g})")
            best = _best(fns, repeat)
            if "python" in best and small <= np.shape(vertices)[0]:  # within the first, unjittered copy: the same at every size
                loop_time[small] = (best["python"], errors["python"])
            if small in loop_time:
                best["python"], errors["python"] = loop_time[small]
            for r in ladder:
                if not r.available:
                    rows.append(Timing(r.name, method, n, float("nan"), 0, float("nan"), r.reason))
                    continue
                m = small if r.name == "python" else n
                rows.append(Timing(r.name, method, n, best[r.name] * n / m, m, errors[r.name]))
    return rows


def _fmt_ns(seconds_per_vertex: float) -> str:
    return f"{seconds_per_vertex * 1e9:.3g} ns"


def conclusion(rows: list[Timing], bandwidth: float) -> str:
    """The lesson's conclusion, in words, from measured rows (:func:`measure_ladder`) and the copy bandwidth.

    For each method at the largest size: which available rung was fastest, its speed-up over the plain
    Python loop and over numpy, and how far it is from the bandwidth floor; then which rungs could not run.
    """
    if not rows:
        raise SkinError("rows: no timings; run measure_ladder first")
    out = []
    n = max(r.vertices for r in rows)
    floor = float(floor_seconds(1, bandwidth))
    for method in dict.fromkeys(r.method for r in rows):
        at = {r.rung: r for r in rows if r.method == method and r.vertices == n and np.isfinite(r.seconds)}
        if not at:
            continue
        best = min(at.values(), key=lambda r: r.seconds)
        text = (f"{method.upper()} at {n:,} vertices: the fastest rung here is {best.rung} "
                f"({best.seconds * 1e3:.3g} ms a frame, {_fmt_ns(best.per_vertex)} a vertex)")
        if "python" in at and best.rung != "python":
            py = at["python"]
            text += f", {py.seconds / best.seconds:,.0f} times the plain Python loop"
            if py.extrapolated:
                text += f" (its time extrapolated from {py.measured_vertices:,} vertices)"
        if "numpy" in at and best.rung != "numpy":
            text += f" and {at['numpy'].seconds / best.seconds:.2g} times numpy"
        text += (f"; the memory floor is {_fmt_ns(floor)} a vertex ({bandwidth / 1e9:.1f} GB/s copy bandwidth), "
                 f"so it runs at {best.per_vertex / floor:.2g} times the floor")
        if "numpy" in at:
            text += f" (numpy: {at['numpy'].per_vertex / floor:.2g} times)"
        out.append(text + ".")
    if any(r.rung == "gpu" and np.isfinite(r.seconds) for r in rows):
        from .. import gpu

        info = gpu.context_info() if gpu.unavailable_reason() is None else None
        if info is not None and info.software:
            out.append(f"The GPU rung ran on {info.renderer}: software OpenGL on the CPU, no graphics card, "
                       "so its times say nothing of a real GPU's (on a laptop's GPU the same shaders run on "
                       "hundreds of cores).")
    missing = {(r.rung, r.reason) for r in rows if r.reason}
    out += [f"Not measured: {reason}" for _, reason in sorted(missing)]
    return "\n".join(out)


_WARM_CHILD = "import json, coursekit.skinning.compiled as c; print(json.dumps(c.warm_up()))"


def compile_times(timeout: float = 600.0) -> tuple[dict[str, float], dict[str, float] | None, bool]:
    """Seconds of numba's first call of each kernel in this process, and in a fresh second process.

    The first process on a machine compiles (and writes the disk cache,
    :func:`coursekit.skinning.compiled.kernel_cache_dir`); the second only loads it.

    Returns
    -------
    here, fresh : dict
        ``{"lbs": s, "dqs": s}``; ``fresh`` is None when the second process failed.
    cached_before : bool
        Whether this process's first calls loaded every kernel from the disk cache (then ``here`` is
        a cache load too, not a compilation): numba's own count of cache hits and misses, so a cache
        that an edit of the kernels made stale counts as the compilation it causes.

    Raises
    ------
    BackendError
        numba is missing (:func:`coursekit.skinning.compiled.unavailable_reason` says so).
    """
    import json

    from . import compiled

    compiled.require()
    here = compiled.warm_up()
    kernels: list[Any] = [compiled._kernel(name) for name in _METHODS]  # numba dispatchers
    stats = [k.stats for k in kernels]
    cached_before = all(sum(st.cache_hits.values()) > 0 and not sum(st.cache_misses.values()) for st in stats)
    out = subprocess.run([sys.executable, "-c", _WARM_CHILD], capture_output=True, text=True, timeout=timeout)
    if out.returncode != 0 or not out.stdout.strip():
        return here, None, cached_before
    return here, json.loads(out.stdout.strip().splitlines()[-1]), cached_before


def kernel_source(method: str) -> str:
    """The Python source of the numba kernel of ``"lbs"`` or ``"dqs"`` (the loop ``njit`` compiles)."""
    from . import compiled

    if method not in _METHODS:
        raise SkinError(f"method={method!r}: the kernels are {', '.join(map(repr, _METHODS))}")
    return inspect.getsource(getattr(compiled, f"_{method}_kernel"))
