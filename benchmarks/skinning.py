"""Skinning speed: coursekit against its peers, every figure a ratio measured in this run.

Run:  python benchmarks/skinning.py [--sizes 10000 100000 1000000] [--repeat 7] [--section lbs ...]

Sections (one function each; append new ones to SECTIONS):

- ``bandwidth``: a numpy copy's memory bandwidth, the yardstick of the floor below;
- ``lbs``: linear blend skinning, 4 influences, 50 bones, float64, per frame:
  * coursekit ``ck.skinning.lbs`` (influences checked once on load: ``validate=False`` per frame; the
    checked call is reported too);
  * libigl's path: ``M = igl.lbs_matrix(V, W)`` once (dense, v x 4m), then ``M @ T`` per frame, with T the
    stacked transposed 3x4 matrices (``T[4 j + c] = column c of A_j``);
  * a scipy.sparse CSR formulation: the same M with its 16 non-zeros per row, built once, ``M @ T`` per frame;
  * the memory-bandwidth floor: bytes that must move per frame (read vertices, joint indices and weights,
    write the result) divided by the copy bandwidth.

- ``dqs``: dual quaternion skinning, the same sizes, random rigid transforms: coursekit ``ck.skinning.dqs``
  against libigl 2.5.1's ``igl.dqs`` (run in its own venv, ``.cache/igl251``, made on first use), numpy
  blending + pytransform3d's ``batch_dq_prod_vector``, and ``lbs``. Targets (issue 7, part 6): dqs <=
  libigl's, and >= 10 times faster than numpy + pytransform3d.

- ``ladder``: chapter 10's rungs side by side, LBS and DQS, per frame: numpy (coursekit's reference path,
  ``compiled=False``), numba (``coursekit.skinning.compiled``, warm, int32 joint indices as a loaded mesh
  keeps them), the GPU (``coursekit.gpu.GPUSkinner``: bone texture upload, transform feedback and read-back
  of a mesh kept in GPU buffers; on llvmpipe that "GPU" is the CPU), libigl (``M @ T`` for LBS, 2.5.1's
  ``igl.dqs``), the memory-bandwidth floor (96 bytes a vertex at the copy bandwidth) and the ratios. It
  also reports numba's first-call compile time and, in a second process, the cached load. Targets (issue
  16, item 3) at 1M vertices: coursekit's ``dqs`` <= libigl's, numba LBS <= 2 x the floor.

Targets at 1M vertices (issue 5, part 8): coursekit <= 1/5 of libigl's per-frame time, and no slower
than the CSR product.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import coursekit as ck
from coursekit.skinning import ladder

BONES = 50
INFLUENCES = 4


def best_time(fn, repeat: int) -> float:
    """Best of ``repeat`` wall-clock times of ``fn()`` after one warm-up call (seconds)."""
    fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def interleaved(fns: dict, repeat: int) -> dict:
    """Best time of each function, measured round-robin so that a busy machine hurts them alike."""
    for f in fns.values():
        f()
    best = {k: np.inf for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def interleaved_with_cpu(fns: dict, repeat: int) -> tuple[dict, dict]:
    """Like :func:`interleaved`, plus each function's best CPU time (all threads of the process).

    On a shared machine the wall clock also counts other people's work; CPU time counts only the work
    done, so its ratios are the steadier ones (threads add up: two threads of 10 ms are 20 ms).
    """
    for f in fns.values():
        f()
    wall = {k: np.inf for k in fns}
    cpu = {k: np.inf for k in fns}
    for _ in range(repeat):
        for k, f in fns.items():
            c0, t0 = time.process_time(), time.perf_counter()
            f()
            wall[k] = min(wall[k], time.perf_counter() - t0)
            cpu[k] = min(cpu[k], time.process_time() - c0)
    return wall, cpu


def copy_bandwidth() -> float:
    """Bytes per second a numpy copy moves (read + write): the lesson's own measurement, best of 7."""
    return ladder.copy_bandwidth(repeat=7)


def skinning_problem(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, 3))
    J = rng.integers(0, BONES, size=(n, INFLUENCES))
    W = rng.random((n, INFLUENCES)) + 1e-3
    W /= W.sum(1, keepdims=True)
    S = ck.trs_to_matrix(rng.normal(size=(BONES, 3)), rng.normal(size=(BONES, 4)), rng.uniform(0.8, 1.2, (BONES, 3)))
    return V, J, W, S


def affine_T(S: np.ndarray) -> np.ndarray:
    """libigl's and the CSR product's right-hand side: (4 m, 3), rows 4 j + c = column c of S_j's top 3 rows."""
    return np.ascontiguousarray(S[:, :3, :].transpose(0, 2, 1).reshape(4 * len(S), 3))


# --------------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------------


def section_bandwidth(args, results: dict) -> None:
    bw = copy_bandwidth()
    results["bandwidth"] = bw
    print(f"numpy copy bandwidth: {bw / 1e9:.1f} GB/s (read + write)")


def section_lbs(args, results: dict) -> None:
    import scipy.sparse as sp

    try:
        import igl
    except ImportError:  # pragma: no cover - libigl is a bench extra
        igl = None
    bw = results.get("bandwidth") or copy_bandwidth()
    print(f"\nlbs: {INFLUENCES} influences, {BONES} bones, float64; per-frame times, best of {args.repeat}")
    header = f"{'vertices':>10} {'coursekit':>10} {'checked':>10} {'libigl':>10} {'CSR':>10} {'floor':>8} " \
             f"{'ck/libigl':>9} {'ck/CSR':>7} {'ck/floor':>8}"
    print(header)
    rows = []
    for n in args.sizes:
        V, J, W, S = skinning_problem(n)
        fns = {
            "ck": lambda: ck.skinning.lbs(V, J, W, S, validate=False),
            "ck_checked": lambda: ck.skinning.lbs(V, J, W, S),
        }
        Vh = np.c_[V, np.ones(n)]
        csr = sp.csr_matrix(
            ((W[:, :, None] * Vh[:, None, :]).ravel(), (J[:, :, None] * 4 + np.arange(4)).ravel(),
             np.arange(0, 16 * n + 1, 16)),
            shape=(n, 4 * BONES),
        )
        fns["csr"] = lambda: csr @ affine_T(S)
        ref = ck.skinning.lbs(V, J, W, S)
        assert np.allclose(fns["csr"](), ref, atol=1e-10), "CSR formulation disagrees"
        t, cpu = interleaved_with_cpu(fns, args.repeat)
        M = None
        if igl is not None:
            dense = np.zeros((n, BONES))
            np.add.at(dense, (np.repeat(np.arange(n), INFLUENCES), J.ravel()), W.ravel())
            M = igl.lbs_matrix(V, dense)  # once, on load: v x 4m dense (1.6 GB at 1M vertices)
            del dense
            igl_frame = lambda: M @ affine_T(S)  # noqa: E731
            assert np.allclose(igl_frame(), ref, atol=1e-10), "libigl disagrees"
            # timed on its own, after the others: its BLAS threads keep spinning for a while after
            # each product and would be charged to whatever runs next
            t_i, cpu_i = interleaved_with_cpu({"igl": igl_frame}, args.repeat)
            t.update(t_i)
            cpu.update(cpu_i)
        moved = V.nbytes + J.nbytes + W.nbytes + ref.nbytes
        floor = moved / bw
        t_igl = t.get("igl", np.nan)
        rows.append({"n": n, **t, "floor": floor, "cpu": cpu})
        print(f"{n:>10,} {t['ck'] * 1e3:>8.2f}ms {t['ck_checked'] * 1e3:>8.2f}ms {t_igl * 1e3:>8.2f}ms "
              f"{t['csr'] * 1e3:>8.2f}ms {floor * 1e3:>6.2f}ms {t['ck'] / t_igl:>9.3f} {t['ck'] / t['csr']:>7.3f} "
              f"{t['ck'] / floor:>8.1f}")
        print(f"{'':>10} cpu time: coursekit {cpu['ck'] * 1e3:.2f}ms, libigl {cpu.get('igl', np.nan) * 1e3:.2f}ms, "
              f"CSR {cpu['csr'] * 1e3:.2f}ms; ck/libigl {cpu['ck'] / cpu.get('igl', np.nan):.3f}, "
              f"ck/CSR {cpu['ck'] / cpu['csr']:.3f}")
        del M, csr
    results["lbs"] = rows
    big = max(rows, key=lambda r: r["n"])
    ok_igl = not np.isfinite(big.get("igl", np.nan)) or big["ck"] <= big["igl"] / 5
    ok_csr = big["ck"] <= big["csr"]
    print(f"targets at {big['n']:,} vertices: coursekit <= libigl / 5: {'yes' if ok_igl else 'NO'} "
          f"({big['ck'] / big.get('igl', np.nan):.3f}); coursekit <= CSR: {'yes' if ok_csr else 'NO'} "
          f"({big['ck'] / big['csr']:.3f})")
    print(f"(bytes moved per vertex: {moved // big['n']}; joint indices as {J.dtype}; cpu count {os.cpu_count()})")


# --------------------------------------------------------------------------------------------------
# dqs (chapter 09)
# --------------------------------------------------------------------------------------------------

IGL_VERSION = "2.5.1"  # the last libigl on PyPI with dqs; coursekit's main venv has a newer one without it

_IGL_CHILD = r"""
import json, sys, time
import numpy as np
import igl
d = np.load(sys.argv[1])
V, J, W, q, t = d["V"], d["J"], d["W"], d["q"], d["t"]
dense = np.zeros((len(V), len(q)))
np.add.at(dense, (np.repeat(np.arange(len(V)), J.shape[1]), J.ravel()), W.ravel())
xyzw = np.ascontiguousarray(q[:, [1, 2, 3, 0]])       # libigl's quaternions are (x, y, z, w)
t = np.ascontiguousarray(t)
best = float("inf")
for _ in range(int(sys.argv[3]) + 1):                  # the first call is a warm-up
    t0 = time.perf_counter()
    U = igl.dqs(V, dense, xyzw, t)
    best = min(best, time.perf_counter() - t0)
np.save(sys.argv[2], U)
print(json.dumps({"seconds": best, "version": igl.__version__}))
"""


def igl_python() -> str | None:
    """The interpreter of a venv with libigl 2.5.1 under ``.cache/igl251``, created on first use (None if that fails)."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / ".cache" / "igl251"
    py = root / "bin" / "python"
    if not py.exists():
        print(f"creating {root} with libigl=={IGL_VERSION} (once) ...", flush=True)
        try:
            subprocess.run([sys.executable, "-m", "venv", str(root)], check=True, capture_output=True, timeout=300)
            subprocess.run([str(py), "-m", "pip", "install", "-q", f"libigl=={IGL_VERSION}", "numpy"], check=True,
                           capture_output=True, timeout=900)
        except Exception as exc:  # no network, no wheel for this Python: report and skip that column
            print(f"  could not set up libigl {IGL_VERSION}: {exc}")
            return None
    return str(py)


def _rigid_problem(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, 3))
    J = rng.integers(0, BONES, size=(n, INFLUENCES))
    W = rng.random((n, INFLUENCES)) + 1e-3
    W /= W.sum(1, keepdims=True)
    q = rng.normal(size=(BONES, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    t = rng.normal(size=(BONES, 3))
    return V, J, W, q, t, ck.trs_to_matrix(t, q)


def _numpy_pytransform3d(V, J, W, S):
    """The peer recipe: blend with numpy (with the sign check), then pytransform3d's batch_dq_prod_vector."""
    from pytransform3d.trajectories import batch_dq_prod_vector

    dq = ck.transforms.dq_from_matrix(S)[J]                    # (v, k, 8)
    pivot = dq[np.arange(len(J)), np.argmax(W, axis=1), :4]
    sign = np.where(np.einsum("vki,vi->vk", dq[..., :4], pivot) < 0, -1.0, 1.0)
    blend = np.einsum("vk,vki->vi", W * sign, dq)
    blend /= np.linalg.norm(blend[:, :4], axis=1, keepdims=True)
    return batch_dq_prod_vector(blend, V)


def bench_dqs(sizes, repeat: int) -> list[dict]:
    """Time ``ck.skinning.dqs`` against libigl 2.5.1's ``igl.dqs``, numpy + pytransform3d, and ``lbs``."""
    import json
    import subprocess
    import tempfile
    from pathlib import Path

    print(f"\ndqs: {INFLUENCES} influences, {BONES} bones (random rigid transforms), float64; best of {repeat}")
    py = igl_python()
    print(f"{'vertices':>10} {'coursekit':>10} {'libigl':>10} {'np+pt3d':>10} {'lbs':>10} {'ck/libigl':>9} "
          f"{'pt3d/ck':>8} {'dqs/lbs':>8}")
    rows = []
    for n in sizes:
        V, J, W, q, t, S = _rigid_problem(n)
        fns = {"ck": lambda: ck.skinning.dqs(V, J, W, S), "lbs": lambda: ck.skinning.lbs(V, J, W, S)}
        ref = fns["ck"]()
        # the peer recipe is slow: time it on at most 200k vertices and scale linearly
        m = min(n, 200_000)
        peer = _numpy_pytransform3d(V[:m], J[:m], W[:m], S)
        assert np.allclose(peer, ref[:m], atol=1e-10), "numpy + pytransform3d disagrees"
        t_ck = interleaved(fns, repeat)
        t_peer = best_time(lambda: _numpy_pytransform3d(V[:m], J[:m], W[:m], S), max(1, repeat // 3)) * n / m
        t_igl = np.nan
        if py is not None:
            with tempfile.TemporaryDirectory() as tmp:
                np.savez(Path(tmp) / "in.npz", V=V, J=J, W=W, q=q, t=t)
                out = subprocess.run([py, "-c", _IGL_CHILD, str(Path(tmp) / "in.npz"), str(Path(tmp) / "out.npy"), str(repeat)],
                                     capture_output=True, text=True, timeout=1800)
                if out.returncode == 0:
                    t_igl = json.loads(out.stdout.strip().splitlines()[-1])["seconds"]
                    U = np.load(Path(tmp) / "out.npy")
                    # libigl skips the sign check: compare where no influence pair of a vertex is antipodal
                    qq = q[J][..., None, :, :] * q[J][..., :, None, :]
                    same_side = np.all(qq.sum(-1) >= 0, axis=(1, 2))
                    assert np.allclose(U[same_side], ref[same_side], atol=1e-9), "libigl disagrees"
                    print(f"  (libigl agrees on the {same_side.mean():.0%} of vertices that need no sign flip)")
                else:
                    print(f"  libigl failed: {out.stderr.strip().splitlines()[-1] if out.stderr else out.returncode}")
            t_ck = {k: min(v, w) for (k, v), w in zip(t_ck.items(), interleaved(fns, repeat).values())}
        rows.append({"n": n, "ck": t_ck["ck"], "igl": t_igl, "numpy_pytransform3d": t_peer, "lbs": t_ck["lbs"]})
        print(f"{n:>10,} {t_ck['ck'] * 1e3:>8.1f}ms {t_igl * 1e3:>8.1f}ms {t_peer * 1e3:>8.1f}ms {t_ck['lbs'] * 1e3:>8.1f}ms "
              f"{t_ck['ck'] / t_igl:>9.3f} {t_peer / t_ck['ck']:>8.1f} {t_ck['ck'] / t_ck['lbs']:>8.2f}")
    big = max(rows, key=lambda r: r["n"])
    ok_igl = not np.isfinite(big["igl"]) or big["ck"] <= big["igl"]
    ok_peer = big["numpy_pytransform3d"] >= 10 * big["ck"]
    print(f"targets at {big['n']:,} vertices: dqs <= libigl {IGL_VERSION} dqs: {'yes' if ok_igl else 'NO'} "
          f"({big['ck'] / big['igl']:.3f}); dqs <= numpy+pytransform3d / 10: {'yes' if ok_peer else 'NO'} "
          f"({big['numpy_pytransform3d'] / big['ck']:.1f}x); dqs / lbs = {big['ck'] / big['lbs']:.2f}")
    print("(coursekit's dqs checks the weights and does the sign check; libigl's does neither and takes dense weights)")
    return rows


def section_dqs(args, results: dict) -> None:
    results["dqs"] = bench_dqs(args.sizes, args.repeat)


# --------------------------------------------------------------------------------------------------
# ladder (chapter 10): numpy, numba, GPU, libigl, the floor
# --------------------------------------------------------------------------------------------------

#: Bytes a vertex must move per LBS frame: position in (24) and out (24), four int32 indices (16), four
#: float64 weights (32).
FLOOR_BYTES = 96

def compile_times() -> tuple[dict, dict | None]:
    """numba's first call in this process, and in a fresh second process (which loads the disk cache)."""
    here, fresh, _ = ladder.compile_times(timeout=900)
    return here, fresh


def _igl_dqs_seconds(py, V, J, W, q, t, repeat: int, ref) -> float:
    import json
    import subprocess
    import tempfile
    from pathlib import Path

    if py is None:
        return np.nan
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "in.npz", V=V, J=J, W=W, q=q, t=t)
        out = subprocess.run([py, "-c", _IGL_CHILD, str(Path(tmp) / "in.npz"), str(Path(tmp) / "out.npy"), str(repeat)],
                             capture_output=True, text=True, timeout=1800)
        if out.returncode != 0:
            return np.nan
        U = np.load(Path(tmp) / "out.npy")
    qq = q[J][..., None, :, :] * q[J][..., :, None, :]
    same_side = np.all(qq.sum(-1) >= 0, axis=(1, 2))
    assert np.allclose(U[same_side], ref[same_side], atol=1e-9), "libigl disagrees"
    return json.loads(out.stdout.strip().splitlines()[-1])["seconds"]


def _ms(x: float) -> str:
    return f"{x * 1e3:>8.2f}ms" if np.isfinite(x) else f"{'-':>10}"


def _ratio(a: float, b: float) -> str:
    return f"{a / b:>8.2f}" if np.isfinite(a) and np.isfinite(b) else f"{'-':>8}"


def section_ladder(args, results: dict) -> None:
    from coursekit import gpu
    from coursekit.skinning import compiled

    try:
        import igl
    except ImportError:  # pragma: no cover - libigl is a bench extra
        igl = None
    bw = results.get("bandwidth") or copy_bandwidth()
    print(f"\nladder (chapter 10): {INFLUENCES} influences, {BONES} bones, float64 (GPU: float32); best of {args.repeat}")
    print(f"floor = {FLOOR_BYTES} bytes a vertex / {bw / 1e9:.1f} GB/s (numpy copy, this run)")
    if compiled.available():
        first, second = compile_times()
        cached = "unavailable" if second is None else ", ".join(f"{k} {v:.2f}s" for k, v in second.items())
        print("numba first call here: " + ", ".join(f"{k} {v:.2f}s" for k, v in first.items())
              + f"; in a second process (disk cache {compiled.kernel_cache_dir()}): {cached}")
    else:
        print(compiled.unavailable_reason())
    gpu_reason = gpu.unavailable_reason()
    print(f"GPU: {gpu.context_info().summary() if gpu_reason is None else gpu_reason}")
    py = igl_python()
    rows = []
    for method in ("lbs", "dqs"):
        print(f"\n{method}: {'vertices':>9} {'numpy':>10} {'numba':>10} {'GPU':>10} {'libigl':>10} {'floor':>10} "
              f"{'np/igl':>8} {'nb/igl':>8} {'gpu/igl':>8} {'np/floor':>8} {'nb/floor':>8} {'gpu/floor':>9}")
        for n in args.sizes:
            V, J, W, q, t, S = _rigid_problem(n)
            J32 = J.astype(np.int32)  # as a loaded mesh keeps them (glTF: u8 or u16)
            skin_fn = ck.skinning.lbs if method == "lbs" else ck.skinning.dqs
            # LBS per frame: influences checked on load, one vertex buffer written every frame (as engines do)
            opts = {"validate": False, "out": np.empty((n, 3))} if method == "lbs" else {}
            ref = skin_fn(V, J, W, S, compiled=False)
            fns = {"numpy": lambda: skin_fn(V, J, W, S, compiled=False, **opts)}
            if compiled.available():
                fns["numba"] = lambda: skin_fn(V, J32, W, S, compiled=True, **opts)
                scale = np.abs(ref).max()
                assert np.allclose(fns["numba"]().copy(), ref, rtol=1e-12, atol=1e-12 * scale), "numba disagrees"
            skinner = None
            if gpu_reason is None:
                skinner = gpu.GPUSkinner(method, V, J, W, BONES)
                diag = np.linalg.norm(ref.max(0) - ref.min(0))
                assert np.abs(skinner.skin(S) - ref).max() <= gpu.GPU_RTOL * diag, "GPU disagrees"
                fns["gpu"] = lambda: skinner.skin(S)
            times = interleaved(fns, args.repeat)
            if skinner is not None:
                skinner.release()
            if method == "lbs" and igl is not None:
                dense = np.zeros((n, BONES))
                np.add.at(dense, (np.repeat(np.arange(n), INFLUENCES), J.ravel()), W.ravel())
                M = igl.lbs_matrix(V, dense)
                del dense
                times["libigl"] = best_time(lambda: M @ affine_T(S), args.repeat)
                del M
            elif method == "dqs":
                times["libigl"] = _igl_dqs_seconds(py, V, J, W, q, t, args.repeat, ref)
            floor = FLOOR_BYTES * n / bw
            g = {k: times.get(k, np.nan) for k in ("numpy", "numba", "gpu", "libigl")}
            rows.append({"method": method, "n": n, **g, "floor": floor})
            print(f"{'':>5}{n:>10,} {_ms(g['numpy'])} {_ms(g['numba'])} {_ms(g['gpu'])} {_ms(g['libigl'])} {_ms(floor)} "
                  f"{_ratio(g['numpy'], g['libigl'])} {_ratio(g['numba'], g['libigl'])} {_ratio(g['gpu'], g['libigl'])} "
                  f"{_ratio(g['numpy'], floor)} {_ratio(g['numba'], floor)} {_ratio(g['gpu'], floor):>9}")
    results["ladder"] = rows
    big = {r["method"]: r for r in rows if r["n"] == max(args.sizes)}
    d, l = big["dqs"], big["lbs"]
    default_dqs = min(d["numba"], d["numpy"]) if compiled.worth_compiling(np.empty((d["n"], 3))) else d["numpy"]
    print(f"\ntargets at {d['n']:,} vertices: coursekit dqs <= libigl {IGL_VERSION} dqs: "
          f"{'yes' if default_dqs <= d['libigl'] else 'NO'} ({default_dqs / d['libigl']:.3f}); "
          f"numba lbs <= 2 x floor: {'yes' if l['numba'] <= 2 * l['floor'] else 'NO'} ({l['numba'] / l['floor']:.2f} x)")
    print("(numpy: coursekit's reference path; numba: what coursekit's lbs/dqs run for meshes of "
          f">= {compiled.COMPILED_MIN_VERTICES:,} vertices when numba is installed; the dqs rungs check the weights and "
          "do the sign check, libigl's dqs does neither)")


SECTIONS = {
    "bandwidth": section_bandwidth,
    "lbs": section_lbs,
    "dqs": section_dqs,
    "ladder": section_ladder,
}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--section", nargs="+", choices=list(SECTIONS), default=list(SECTIONS))
    args = p.parse_args(argv)
    results: dict = {}
    print(f"coursekit {ck.__version__}, numpy {np.__version__}, python {sys.version.split()[0]}")
    for name in args.section:
        SECTIONS[name](args, results)
    return results


if __name__ == "__main__":
    main()
