"""The compiled CPU rung (coursekit.skinning.compiled): numba's kernels equal to numpy's reference path on
random rigs (antipodal and orthogonal quaternions, tied weights included), the same errors for the same bad
input, the dispatch of the default lbs/dqs, the disk cache across processes, and the package without numba."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit.transforms as tf
from coursekit.errors import BackendError, DualQuaternionError, MatrixError, ShapeError, SkinError, WeightsError
from coursekit.skinning import compiled, dqs, dqs_loop, lbs, lbs_loop

pytestmark = pytest.mark.skipif(not compiled.available(), reason=str(compiled.unavailable_reason()))

SETTINGS = settings(max_examples=60, deadline=None)
RTOL = 1e-12  # the compiled path against numpy's, relative to the result's magnitude

# Quaternions drawn from a small set so that hypothesis meets exact antipodes (q and -q, the same
# rotation), exactly orthogonal pairs (q_a . q_b = 0, the sign check's tie) and near-antipodes.
_QUATS = [
    (1.0, 0.0, 0.0, 0.0), (-1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, -1.0, 0.0),
    (0.5, 0.5, 0.5, 0.5), (-0.5, -0.5, -0.5, -0.5), (np.cos(1.5), np.sin(1.5), 0.0, 0.0),
    (-np.cos(1.5), -np.sin(1.5) + 1e-9, 0.0, 0.0),
]


def close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * scale)


@st.composite
def rigs(draw, rigid: bool = True):
    """A random rig: v vertices, k influences (tied and zero weights likely), j joints, skin matrices."""
    v = draw(st.integers(1, 40))
    k = draw(st.integers(1, 6))
    j = draw(st.integers(1, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    J = rng.integers(0, j, size=(v, k))
    steps = draw(st.sampled_from([None, 2, 4]))  # quantized weights make ties (the pivot's tie-break)
    W = rng.random((v, k)) if steps is None else rng.integers(0, steps + 1, size=(v, k)).astype(float)
    W[W.sum(axis=1) == 0, 0] = 1.0
    W /= W.sum(axis=1, keepdims=True)
    picks = draw(st.lists(st.sampled_from(range(len(_QUATS) + 1)), min_size=j, max_size=j))
    q = np.array([_QUATS[p] if p < len(_QUATS) else rng.normal(size=4) for p in picks])
    t = rng.normal(size=(j, 3)) * draw(st.sampled_from([0.0, 1.0, 100.0]))
    S = tf.trs_to_matrix(t, q) if rigid else tf.trs_to_matrix(t, q, rng.uniform(0.5, 2.0, (j, 3)))
    V = rng.normal(size=(v, 3)) * draw(st.sampled_from([1.0, 1e3]))
    N = rng.normal(size=(v, 3))
    return V, J, W, S, N


@SETTINGS
@given(rigs(rigid=False))
def test_lbs_compiled_equals_numpy(rig):
    V, J, W, S, _ = rig
    ref = lbs(V, J, W, S, compiled=False)
    close(compiled.lbs_compiled(V, J, W, S), ref)
    close(compiled.lbs_compiled(V, J.astype(np.int32), W, S, validate=False), ref)
    close(lbs(V, J, W, S, compiled=True), ref)
    close(ref, lbs_loop(V, J, W, S))  # and numpy against the slides' loop, independently written
    # one vertex buffer written frame after frame, on both paths: the result is the buffer, overwritten
    buffer = np.full((len(V), 3), np.nan)
    assert compiled.lbs_compiled(V, J.astype(np.int32), W, S, out=buffer) is buffer
    close(buffer, ref)
    buffer[:] = np.nan
    assert lbs(V, J, W, S, compiled=False, out=buffer) is buffer
    close(buffer, ref)


@pytest.mark.parametrize("compiled_path", [True, False])
def test_a_bad_output_buffer_is_refused_naming_the_fix(compiled_path):
    V = np.zeros((5, 3))
    J = np.zeros((5, 1), dtype=int)
    W = np.ones((5, 1))
    S = np.eye(4)[None]
    bad = {
        "wrong shape": np.empty((4, 3)), "float32": np.empty((5, 3), np.float32), "not C-ordered": np.empty((3, 5)).T,
        "a list": [[0.0] * 3] * 5, "read-only": np.empty((5, 3)),
    }
    bad["read-only"].flags.writeable = False
    for name, out in {**bad, "the vertices": V}.items():
        with pytest.raises(ShapeError, match="out:") as err:
            lbs(V, J, W, S, compiled=compiled_path, out=out)
        assert ("np.empty((5, 3))" in str(err.value)) or name == "the vertices", name
        assert name != "the vertices" or "shares memory with vertices" in str(err.value)


@SETTINGS
@given(rigs(), st.booleans())
def test_dqs_compiled_equals_numpy_with_the_sign_check(rig, sign_check):
    V, J, W, S, N = rig
    try:
        ref, ref_n = dqs(V, J, W, S, normals=N, compiled=False, sign_check=sign_check)
    except DualQuaternionError:  # influences that cancel (possible without the sign check): both must say so
        with pytest.raises(DualQuaternionError):
            compiled.dqs_compiled(V, J, W, S, normals=N, sign_check=sign_check)
        return
    pos, nrm = compiled.dqs_compiled(V, J, W, S, normals=N, sign_check=sign_check)
    close(pos, ref)
    close(nrm, ref_n)
    close(compiled.dqs_compiled(V, J.astype(np.int32), W, S, sign_check=sign_check), ref)
    if sign_check:
        close(pos, dqs_loop(V, J, W, S))


@SETTINGS
@given(rigs(), st.data())
def test_dqs_compiled_does_not_depend_on_the_signs_of_the_dual_quaternions(rig, data):
    """Antipodal inputs: Q and -Q are the same transform, so flipping any of them changes nothing.

    Except at the sign check's genuine tie: an influence exactly orthogonal to the pivot (q . q_p = 0)
    keeps its given sign, so there the result does depend on it; such vertices are left out here (both
    paths still agree on them, see test_dqs_compiled_equals_numpy_with_the_sign_check).
    """
    V, J, W, S, _ = rig
    dq = tf.dq_from_matrix(S)
    flips = np.array(data.draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=len(dq), max_size=len(dq))))
    pivot = J[np.arange(len(J)), np.argmax(W, axis=1)]
    tie = (np.abs(np.einsum("vki,vi->vk", dq[J, :4], dq[pivot, :4])) < 1e-9).any(axis=1)
    a = compiled.dqs_compiled(V, J, W, dq)
    b = compiled.dqs_compiled(V, J, W, flips[:, None] * dq)
    close(b[~tie], a[~tie])
    close(b, dqs(V, J, W, flips[:, None] * dq, compiled=False))


def test_the_sign_check_matters_on_an_antipodal_pair():
    """Two influences with the same rotation, one given as -q: with the check the vertex moves rigidly,
    without it the blend cancels (and both paths refuse it)."""
    q = np.array([np.cos(0.4), 0.0, np.sin(0.4), 0.0])
    dq = np.stack([tf.dq_from_rotation_translation(q, [1.0, 2.0, 3.0]), -tf.dq_from_rotation_translation(q, [1.0, 2.0, 3.0])])
    V = np.array([[0.3, -0.2, 1.0]])
    J, W = np.array([[0, 1]]), np.array([[0.5, 0.5]])
    expected = tf.dq_transform_points(dq[0], V)
    close(compiled.dqs_compiled(V, J, W, dq), expected)
    for path in (lambda: compiled.dqs_compiled(V, J, W, dq, sign_check=False),
                 lambda: dqs(V, J, W, dq, sign_check=False, compiled=False)):
        with pytest.raises(DualQuaternionError, match="vertex 0: the blended dual quaternion has a zero real part"):
            path()


def test_the_pivot_is_the_first_of_tied_largest_weights():
    """Three joints: 0 and 2 orthogonal-ish on opposite sides of 1; with tied weights the first wins,
    and the result then differs from the one with the other pivot, so the tie-break is visible."""
    qs = np.array([[1.0, 0.0, 0.0, 0.0], [np.cos(1.2), np.sin(1.2), 0, 0], [np.cos(2.4), np.sin(2.4), 0, 0]])
    dq = tf.dq_from_rotation_translation(qs, np.zeros((3, 3)))
    V = np.array([[0.0, 1.0, 0.0]])
    for J in (np.array([[0, 2, 1]]), np.array([[2, 0, 1]])):
        W = np.array([[0.4, 0.4, 0.2]])
        close(compiled.dqs_compiled(V, J, W, dq), dqs(V, J, W, dq, compiled=False))
        close(compiled.dqs_compiled(V, J, W, dq), dqs_loop(V, J, W, dq))
    a = compiled.dqs_compiled(V, np.array([[0, 2, 1]]), np.array([[0.4, 0.4, 0.2]]), dq)
    b = compiled.dqs_compiled(V, np.array([[2, 0, 1]]), np.array([[0.4, 0.4, 0.2]]), dq)
    assert not np.allclose(a, b)


def _bad_inputs():
    rng = np.random.default_rng(3)
    V = rng.normal(size=(10, 3))
    J = rng.integers(0, 3, size=(10, 2))
    W = np.full((10, 2), 0.5)
    S = tf.trs_to_matrix(rng.normal(size=(3, 3)), rng.normal(size=(3, 4)))
    cases = {
        "index": (V, np.where(np.arange(10)[:, None] == 7, 3, J), W, S),
        "negative index": (V, np.where(np.arange(10)[:, None] == 2, -1, J), W, S),
        "nan weight": (V, J, np.where(np.arange(10)[:, None] == 4, np.nan, W), S),
        "negative weight": (V, J, W + np.where(np.arange(10)[:, None] == 5, [[-0.6, 0.6]], 0.0), S),
        "sum": (V, J, W * np.where(np.arange(10)[:, None] == 6, 0.9, 1.0), S),
        "shape": (V, J[:9], W[:9], S),
        "float joints": (V, J.astype(float), W, S),
        "nan vertex": (np.where(np.arange(10)[:, None] == 1, np.nan, V), J, W, S),
        "vertices 2d": (V[:, :2], J, W, S),
        "one matrix": (V, J, W, S[0]),
        "transposed": (V, J, W, np.swapaxes(S, 1, 2)),
        "list skin": (V, J, W, "no"),
    }
    return cases


@pytest.mark.parametrize("case", list(_bad_inputs()))
@pytest.mark.parametrize("method", ["lbs", "dqs"])
def test_bad_input_gets_the_numpy_paths_error(case, method):
    args = _bad_inputs()[case]
    numpy_path = (lambda: lbs(*args, compiled=False)) if method == "lbs" else (lambda: dqs(*args, compiled=False))
    fast = compiled.lbs_compiled if method == "lbs" else compiled.dqs_compiled
    try:
        ref = numpy_path()
    except (WeightsError, ShapeError, SkinError, MatrixError) as expected:
        with pytest.raises(type(expected)) as got:
            fast(*args)
        assert str(got.value) == str(expected)
    else:  # what numpy accepts (whole-number float joints), the kernel accepts too
        assert case == "float joints"
        close(fast(*args), ref)


def test_unchecked_influences_still_guard_the_index_range():
    V, J, W = np.zeros((4, 3)), np.array([[0], [1], [5], [0]]), np.ones((4, 1))
    with pytest.raises(WeightsError, match="vertex 2: joint index 5 is out of range for 2 skin matrices"):
        compiled.lbs_compiled(V, J, W, np.stack([np.eye(4)] * 2), validate=False)


def test_normalize_and_rigid_bind_go_through_the_contract():
    rng = np.random.default_rng(5)
    V, J, W = rng.normal(size=(20, 3)), rng.integers(0, 4, size=(20, 3)), rng.random((20, 3))
    S = tf.trs_to_matrix(rng.normal(size=(4, 3)), rng.normal(size=(4, 4)))
    close(compiled.lbs_compiled(V, J, W, S, normalize=True), lbs(V, J, W, S, normalize=True, compiled=False))
    close(compiled.dqs_compiled(V, J, W, S, normalize=True), dqs(V, J, W, S, normalize=True, compiled=False))
    close(compiled.lbs_compiled(V, J[:, 0], None, S), lbs(V, J[:, 0], None, S, compiled=False))
    with pytest.raises(MatrixError, match="not rigid"):
        compiled.dqs_compiled(V, J, W / W.sum(1, keepdims=True), S @ np.diag([2.0, 1, 1, 1]))


def test_the_default_paths_dispatch_big_meshes_to_the_kernels(monkeypatch):
    rng = np.random.default_rng(7)
    V, J = rng.normal(size=(50, 3)), rng.integers(0, 3, size=(50, 2))
    W = np.full((50, 2), 0.5)
    S = tf.trs_to_matrix(rng.normal(size=(3, 3)), rng.normal(size=(3, 4)))
    calls = []
    for name in ("lbs_compiled", "dqs_compiled"):
        real = getattr(compiled, name)
        monkeypatch.setattr(compiled, name, lambda *a, _real=real, _name=name, **k: calls.append(_name) or _real(*a, **k))
    lbs(V, J, W, S)
    dqs(V, J, W, S)
    assert calls == []  # below the threshold: numpy
    monkeypatch.setattr(compiled, "COMPILED_MIN_VERTICES", 50)
    close(lbs(V, J, W, S), lbs(V, J, W, S, compiled=False))
    close(dqs(V, J, W, S), dqs(V, J, W, S, compiled=False))
    dqs(V, J, W, S, threads=1)  # an explicit numpy knob keeps numpy
    dqs(V, J, W, S, scale="two_phase")  # scale and shear: numpy only
    assert calls == ["lbs_compiled", "dqs_compiled"]


def test_without_numba_the_package_works_and_says_why(monkeypatch):
    """A fresh copy of the module imported with numba blocked, and the dispatch with numba gone."""
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` now raises ImportError
    spec = importlib.util.spec_from_file_location("coursekit.skinning.compiled_without_numba", compiled.__file__)
    fresh = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fresh)
    assert not fresh.available()
    reason = fresh.unavailable_reason()
    assert reason.startswith("the compiled rung is unavailable: numba is not installed (pip install numba)")
    with pytest.raises(BackendError, match=r"numba is not installed \(pip install numba\)"):
        fresh.lbs_compiled(np.zeros((1, 3)), [[0]], [[1.0]], np.eye(4)[None])
    assert not fresh.worth_compiling(np.zeros((10**6, 3)))

    monkeypatch.setattr(compiled, "numba", None)
    monkeypatch.setattr(compiled, "COMPILED_MIN_VERTICES", 1)
    V, J, W = np.ones((3, 3)), np.zeros((3, 1), int), np.ones((3, 1))
    S = np.eye(4)[None]
    np.testing.assert_array_equal(lbs(V, J, W, S), V)  # numpy still does the work
    np.testing.assert_array_equal(dqs(V, J, W, S), V)
    with pytest.raises(BackendError, match="pip install numba"):
        dqs(V, J, W, S, compiled=True)


@pytest.mark.slow
def test_a_second_process_loads_the_kernels_from_the_disk_cache(tmp_path):
    code = (
        "import json, coursekit.skinning.compiled as c; c.warm_up(); "
        "print(json.dumps({k: [sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())] "
        "for k, d in c._compiled.items()}))"
    )
    env = {**os.environ, "COURSEKIT_CACHE_DIR": str(tmp_path)}
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, out.stderr
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    first, second = runs
    assert all(hits == 0 and misses > 0 for hits, misses in first.values()), first
    assert all(hits > 0 and misses == 0 for hits, misses in second.values()), second
    assert list((tmp_path / "numba").rglob("*.nbi")), "no index files in coursekit's cache folder"
