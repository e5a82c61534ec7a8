"""coursekit.skinning (rigid, lbs, normals, weights): fast == loop, peers (libigl, scipy.sparse), properties, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit import skinning as sk
from coursekit.errors import ShapeError, SkinError, WeightsError

SETTINGS = settings(max_examples=40, deadline=None)


def random_skin(rng, j, scale=False):
    """j random affine skinning matrices (rotation, translation, optionally non-uniform scale)."""
    q = rng.normal(size=(j, 4))
    t = rng.normal(size=(j, 3))
    s = rng.uniform(0.5, 2.0, size=(j, 3)) if scale else None
    return ck.trs_to_matrix(t, q, s)


def random_influences(rng, v, k, j, zeros=False):
    J = rng.integers(0, j, size=(v, k))
    W = rng.random((v, k)) + (0.0 if zeros else 1e-3)
    if zeros:
        W[rng.random((v, k)) < 0.3] = 0.0
        W[:, 0] += 1e-3
    return J, W / W.sum(1, keepdims=True)


def reference_lbs(V, J, W, S):
    """The skinning equation with plain einsum, all at once (no blocks, no blended matrix)."""
    Vh = np.c_[V, np.ones(len(V))]
    return np.einsum("vk,vkij,vj->vi", W, S[J], Vh)[:, :3]


cases = st.tuples(st.integers(0, 2**31 - 1), st.integers(1, 60), st.integers(1, 6), st.integers(1, 9), st.booleans())


# --------------------------------------------------------------------------------------------------
# fast == loop, and properties
# --------------------------------------------------------------------------------------------------


@SETTINGS
@given(cases)
def test_lbs_fast_equals_loop(case):
    seed, v, k, j, scale = case
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(v, 3)) * 3
    J, W = random_influences(rng, v, k, j, zeros=scale)
    S = random_skin(rng, j, scale)
    fast = sk.lbs(V, J, W, S)
    assert np.allclose(fast, sk.lbs_loop(V, J, W, S), atol=1e-12)
    assert np.allclose(fast, reference_lbs(V, J, W, S), atol=1e-12)


@SETTINGS
@given(cases)
def test_rigid_fast_equals_loop_and_lbs_with_one_influence(case):
    seed, v, _, j, scale = case
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(v, 3))
    joint = rng.integers(0, j, size=v)
    S = random_skin(rng, j, scale)
    fast = sk.rigid(V, joint, S)
    assert np.allclose(fast, sk.rigid_loop(V, joint, S), atol=1e-12)
    assert np.allclose(fast, sk.lbs(V, joint[:, None], np.ones((v, 1)), S), atol=1e-12)
    # and v' = S_n v for one vertex by hand
    n = joint[0]
    assert np.allclose(fast[0], S[n, :3, :3] @ V[0] + S[n, :3, 3])


@SETTINGS
@given(cases)
def test_lbs_at_the_base_pose_is_the_identity(case):
    seed, v, k, j, _ = case
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, k, j)
    S = np.tile(np.eye(4), (j, 1, 1))  # S = K B = I while the skeleton is in its base pose
    assert np.allclose(sk.lbs(V, J, W, S), V, atol=1e-12)


@SETTINGS
@given(cases)
def test_same_matrix_on_every_influence_is_that_matrix(case):
    # a partition of unity: if all influences agree, blending changes nothing
    seed, v, k, j, scale = case
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, k, j)
    M = random_skin(rng, 1, scale)[0]
    S = np.repeat(M[None], j, axis=0)
    assert np.allclose(sk.lbs(V, J, W, S), V @ M[:3, :3].T + M[:3, 3], atol=1e-10)


def test_weights_that_sum_to_sigma_scale_the_mesh_toward_the_origin():
    rng = np.random.default_rng(4)
    V = rng.normal(size=(50, 3))
    J, W = random_influences(rng, 50, 4, 5)
    S = random_skin(rng, 5)
    out = sk.lbs(V, J, 0.8 * W, S, validate=False)
    assert np.allclose(out, 0.8 * sk.lbs(V, J, W, S))
    base = sk.lbs(V, J, 0.8 * W, np.tile(np.eye(4), (5, 1, 1)), validate=False)
    assert np.allclose(base, 0.8 * V)


def test_blocks_and_threads_agree_with_the_reference():
    # more vertices than one block and than the two-thread threshold, an odd count
    rng = np.random.default_rng(7)
    v = sk.linear._THREAD_MIN + 3 * sk.BLOCK_SIZE + 17
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, 4, 50)
    S = random_skin(rng, 50, scale=True)
    assert np.allclose(sk.lbs(V, J, W, S), reference_lbs(V, J, W, S), atol=1e-12)
    assert np.allclose(sk.lbs(V, J.astype(np.int32), W, S, validate=False), reference_lbs(V, J, W, S), atol=1e-12)


@pytest.mark.parametrize("k", [1, 3, 4, 7])
def test_numpy_and_sparse_kernels_agree(k):
    # the fast path runs scipy's sparse kernels; the numpy path is its fallback: both must be exact
    rng = np.random.default_rng(k)
    v = 3 * sk.linear._SPARSE_ROWS + 5
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, k, 11)
    S = random_skin(rng, 11, scale=True)
    S12 = np.ascontiguousarray(S[:, :3, :].reshape(-1, 12))
    a, b = np.empty((v, 3)), np.empty((v, 3))
    sk.linear._lbs_range_sparse(V, J.astype(np.intp), W, S12, a, 0, v)
    sk.linear._lbs_range_numpy(V, J.astype(np.intp), W, S12, b, 0, v)
    ref = reference_lbs(V, J, W, S)
    assert np.allclose(a, ref, atol=1e-12) and np.allclose(b, ref, atol=1e-12)


def test_blended_matrices_apply_like_lbs():
    rng = np.random.default_rng(2)
    V = rng.normal(size=(30, 3))
    J, W = random_influences(rng, 30, 3, 4)
    S = random_skin(rng, 4)
    M = sk.blended_matrices(J, W, S)
    assert M.shape == (30, 4, 4)
    assert np.allclose(np.einsum("vij,vj->vi", M[:, :3, :3], V) + M[:, :3, 3], sk.lbs(V, J, W, S))
    assert np.allclose(M[:, 3], [0, 0, 0, 1])


# --------------------------------------------------------------------------------------------------
# peers: libigl's lbs_matrix and a scipy.sparse CSR formulation
# --------------------------------------------------------------------------------------------------


def igl_T(S):
    """libigl's T: (dim+1) m x dim, the transposed 3x4 affine matrices A_j^T stacked (row 4 j + c = column c of A_j).

    lbs_matrix puts w_ij (x, y, z, 1)_c in column 4 j + c of row i (checked here on a 2-vertex example).
    """
    m = len(S)
    return np.ascontiguousarray(S[:, :3, :].transpose(0, 2, 1).reshape(4 * m, 3))


def test_lbs_matches_libigl_lbs_matrix():
    igl = pytest.importorskip("igl")
    small = igl.lbs_matrix(np.array([[2.0, 3, 5], [7, 11, 13]]), np.array([[1.0, 0, 0], [0, 0.5, 0.5]]))
    assert np.allclose(small[1], [0, 0, 0, 0, 3.5, 5.5, 6.5, 0.5, 3.5, 5.5, 6.5, 0.5])
    rng = np.random.default_rng(11)
    v, m = 500, 7
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, 4, m)
    dense = np.zeros((v, m))
    np.add.at(dense, (np.repeat(np.arange(v), 4), J.ravel()), W.ravel())
    M = igl.lbs_matrix(V, dense)
    S = random_skin(rng, m, scale=True)
    assert M.shape == (v, 4 * m)
    assert np.allclose(M @ igl_T(S), sk.lbs(V, J, W, S), atol=1e-12)


def test_lbs_matches_a_sparse_csr_formulation():
    rng = np.random.default_rng(12)
    v, k, m = 800, 4, 9
    V = rng.normal(size=(v, 3))
    J, W = random_influences(rng, v, k, m, zeros=True)
    # row v, columns 4 n + c: w_i * (x, y, z, 1)_c ; T rows 4 n + c: column c of S_n's top 3 rows
    Vh = np.c_[V, np.ones(v)]
    data = (W[:, :, None] * Vh[:, None, :]).ravel()
    cols = (J[:, :, None] * 4 + np.arange(4)).ravel()
    M = sp.csr_matrix((data, (np.repeat(np.arange(v), 4 * k), cols)), shape=(v, 4 * m))
    S = random_skin(rng, m)
    T = S[:, :3, :].transpose(0, 2, 1).reshape(4 * m, 3)
    assert np.allclose(M @ T, sk.lbs(V, J, W, S), atol=1e-12)


# --------------------------------------------------------------------------------------------------
# normals
# --------------------------------------------------------------------------------------------------


@SETTINGS
@given(cases)
def test_normals_fast_equal_loop_and_stay_perpendicular_to_skinned_tangents(case):
    seed, v, k, j, scale = case
    rng = np.random.default_rng(seed)
    N = rng.normal(size=(v, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    J, W = random_influences(rng, v, k, j)
    S = random_skin(rng, j, scale=True)
    M = sk.blended_matrices(J, W, S)[:, :3, :3]
    if np.min(np.abs(np.linalg.det(M))) < 1e-3:  # a blend near-singular: the inverse is ill-defined
        return
    fast = sk.lbs_normals(N, J, W, S)
    assert np.allclose(fast, sk.lbs_normals_loop(N, J, W, S), atol=1e-9)
    assert np.allclose(np.linalg.norm(fast, axis=1), 1.0)
    # any tangent t (perpendicular to n) moves with the blended matrix: t' = A t; n' must stay perpendicular
    t = np.cross(N, rng.normal(size=(v, 3)))
    t_skinned = np.einsum("vij,vj->vi", M, t)
    assert np.allclose(np.einsum("vi,vi->v", fast, t_skinned), 0.0, atol=1e-9 * (1 + np.abs(t_skinned).max()))
    # and it is on the same side as the blended matrix maps the surface (not flipped)
    assert np.all(np.einsum("vi,vi->v", fast, np.einsum("vij,vj->vi", M, N)) > 0)


def test_normals_by_finite_differences_of_the_skinned_map():
    # fixed weights: the skinning map is affine per vertex, so a finite difference along a tangent is exact
    rng = np.random.default_rng(5)
    v = 40
    P = rng.normal(size=(v, 3))
    N = rng.normal(size=(v, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    J, W = random_influences(rng, v, 3, 5)
    S = random_skin(rng, 5, scale=True)
    n_skinned = sk.lbs_normals(N, J, W, S)
    for _ in range(3):
        t = np.cross(N, rng.normal(size=(v, 3)))
        h = 1e-4
        dt = (sk.lbs(P + h * t, J, W, S) - sk.lbs(P - h * t, J, W, S)) / (2 * h)
        assert np.allclose(np.einsum("vi,vi->v", n_skinned, dt), 0, atol=1e-7)


def test_rigid_normals_under_non_uniform_scale_use_the_inverse_transpose():
    S = ck.trs_to_matrix([1.0, 2.0, 3.0], ck.quat_from_axis_angle([0, 0, 1], 0.3), [3.0, 1.0, 1.0])[None]
    n = np.array([[1.0, 1.0, 0.0]]) / np.sqrt(2)
    got = sk.rigid_normals(n, [0], S)
    want = np.linalg.inv(S[0, :3, :3]).T @ n[0]
    assert np.allclose(got[0], want / np.linalg.norm(want))
    # transforming the normal like a vector would be wrong here: it is no longer perpendicular
    wrong = S[0, :3, :3] @ n[0]
    assert not np.allclose(wrong / np.linalg.norm(wrong), got[0], atol=1e-3)


def test_mirror_keeps_normals_outward():
    S = np.diag([-1.0, 1.0, 1.0, 1.0])[None]
    n = np.array([[1.0, 0.0, 0.0]])
    assert np.allclose(sk.rigid_normals(n, [0], S), [[-1.0, 0.0, 0.0]])


def test_vertex_normals_of_a_skinned_rigid_region_match_skinned_normals():
    tube = ck.data.tube(bones=2, rigid=True, caps=False)
    prim = tube.primitives[0]
    S = tube.skinning_matrices("bend", 1.0)[0]
    pos = sk.rigid(prim.positions, prim.joints[:, 0], S)
    by_faces = sk.vertex_normals(pos, prim.faces)
    skinned = sk.rigid_normals(prim.normals, prim.joints[:, 0], S)
    # away from the joint and the open ends, every vertex and its neighbours follow one bone
    x = prim.positions[:, 0]
    inside = (np.abs(x - 2.0) > 0.3) & (x > 0.3) & (x < 3.7)
    assert np.allclose(by_faces[inside], skinned[inside], atol=1e-9)


def test_vertex_normals_of_a_box_point_out():
    from coursekit.data.meshes import box_mesh

    P, F, N = box_mesh([-1, -1, -1], [1, 1, 1])
    vn = sk.vertex_normals(P, F)
    assert np.allclose(vn, N)
    assert np.all(np.einsum("vi,vi->v", vn, P) > 0)


# --------------------------------------------------------------------------------------------------
# weight tools
# --------------------------------------------------------------------------------------------------


def test_validate_accepts_good_weights_and_returns_copies():
    J = np.array([[0, 1], [1, 1]])
    W = np.array([[0.5, 0.5], [1.0, 0.0]], dtype=np.float32)
    j, w = sk.validate_weights(J, W, joint_count=2)
    assert j.dtype == np.int64 and w.dtype == np.float64
    assert w is not W and np.allclose(w, W)


def test_validate_messages_name_the_vertex_and_the_fix():
    J = np.zeros((20, 2), int)
    W = np.tile([0.5, 0.5], (20, 1))
    W[17] = [0.43, 0.5]
    with pytest.raises(WeightsError, match=r"vertex 17: weights sum to 0.93, not 1 \(pass normalize=True to rescale\)"):
        sk.validate_weights(J, W, 2)
    j, w = sk.validate_weights(J, W, 2, normalize=True)
    assert np.allclose(w.sum(1), 1) and np.allclose(w[17], [0.43 / 0.93, 0.5 / 0.93])


@pytest.mark.parametrize(
    "joints, weights, count, pattern",
    [
        ([[0, 5]], [[0.5, 0.5]], 3, r"vertex 0: joint index 5 is out of range for 3 skin matrices; use 0..2"),
        ([[0, -1]], [[0.5, 0.5]], 3, r"vertex 0: joint index -1 is negative"),
        ([[0, 1], [0, 1]], [[0.5, 0.5]], 3, r"differ in shape"),
        ([[0, 1]], [[np.nan, 1.0]], 3, r"vertex 0: .*NaN"),
        ([[0, 1], [1, 2]], [[0.5, 0.5], [1.5, -0.5]], 3, r"vertex 1: weight -0.5 is negative"),
        ([[0.5, 1]], [[0.5, 0.5]], 3, r"whole numbers"),
        (np.zeros((2, 0), int), np.zeros((2, 0)), 3, r"at least one"),
        (np.zeros((2, 2, 2), int), np.zeros((2, 2, 2)), 3, r"expected shape \(v, k\)"),
    ],
)
def test_validate_rejects_bad_influences(joints, weights, count, pattern):
    with pytest.raises(WeightsError, match=pattern):
        sk.validate_weights(joints, weights, count)


def test_normalize_and_zero_rows():
    assert np.allclose(sk.normalize_weights([[1, 3], [2, 2]]), [[0.25, 0.75], [0.5, 0.5]])
    with pytest.raises(WeightsError, match=r"vertex 1: all weights are 0"):
        sk.normalize_weights([[1, 0], [0, 0]])
    with pytest.raises(WeightsError, match="vertex 0"):
        sk.lbs(np.zeros((1, 3)), [[0, 0]], [[0.0, 0.0]], np.eye(4)[None], normalize=True)


@SETTINGS
@given(st.integers(0, 2**31 - 1), st.integers(1, 8), st.integers(1, 8))
def test_top_k_keeps_the_largest_and_renormalizes(seed, m, k):
    rng = np.random.default_rng(seed)
    J = rng.integers(0, 20, size=(30, m))
    W = rng.random((30, m)) + 1e-6
    jk, wk = sk.top_k_weights(J, W, k)
    kk = min(k, m)
    assert jk.shape == wk.shape == (30, kk)
    assert np.allclose(wk.sum(1), 1)
    assert np.all(np.diff(wk, axis=1) <= 1e-15)  # strongest first
    # the kept raw weights are the kk largest of each row
    kept = np.sort(np.take_along_axis(W, np.argsort(-W, 1, kind="stable")[:, :kk], 1), 1)
    assert np.allclose(np.sort(wk * np.sort(W, 1)[:, ::-1][:, :kk].sum(1, keepdims=True), 1), kept)
    if k >= m:  # nothing dropped: the same skinning as before
        S = random_skin(rng, 20)
        V = rng.normal(size=(30, 3))
        assert np.allclose(sk.lbs(V, jk, wk, S), sk.lbs(V, J, W, S, normalize=True))


def test_top_k_error_is_zero_at_the_base_pose_and_not_in_motion():
    rng = np.random.default_rng(3)
    V = rng.normal(size=(100, 3))
    J, W = random_influences(rng, 100, 8, 12)
    jk, wk = sk.top_k_weights(J, W, 4)
    I = np.tile(np.eye(4), (12, 1, 1))
    assert np.allclose(sk.lbs(V, jk, wk, I), V)
    S = random_skin(rng, 12)
    err = np.linalg.norm(sk.lbs(V, jk, wk, S) - sk.lbs(V, J, W, S), axis=1)
    assert err.max() > 1e-3
    with pytest.raises(WeightsError, match="k >= 1"):
        sk.top_k_weights(J, W, 0)


def test_weights_from_distance_rigid_and_smooth():
    starts = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    ends = np.array([[1.0, 0, 0], [2.0, 0, 0]])
    pts = np.array([[0.2, 0.5, 0], [1.0, 0.5, 0], [1.8, 0, 0.5], [1.1, 0.0, 0.5]])
    j, w = sk.weights_from_distance(pts, starts, ends, None)
    assert j[:, 0].tolist() == [0, 1, 1, 1] and np.all(w == 1)  # on the joint, the child bone wins
    j, w = sk.weights_from_distance(pts, starts, ends, 0.2, k=2)
    assert np.allclose(w.sum(1), 1)
    at_joint = w[1]
    assert np.allclose(at_joint, [0.5, 0.5])
    # the radial distance cancels: 0.1 past the joint, the ratio is exp(-(0.1/0.2)^2)
    w_child = w[3][j[3] == 1][0]
    w_parent = w[3][j[3] == 0][0]
    assert np.isclose(w_parent / w_child, np.exp(-0.25))
    assert np.allclose(sk.point_segment_distance(pts, starts, ends)[0], [0.5, np.hypot(0.8, 0.5)])


# --------------------------------------------------------------------------------------------------
# bad input to the skinning functions
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "fn, args, err, pattern",
    [
        (sk.lbs, (np.zeros((2, 3)), [[0], [3]], [[1.0], [1.0]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "vertex 1: joint index 3 is out of range"),
        (sk.lbs, (np.zeros((2, 3)), [[0], [1]], [[1.0, 0.0], [1.0, 0.0]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "differ in shape"),
        (sk.lbs, (np.zeros((3, 3)), [[0], [1]], [[1.0], [1.0]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "2 rows but there are 3 vertices"),
        (sk.lbs, (np.zeros((1, 3)), [[0, 1]], [[np.nan, 1.0]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "NaN"),
        (sk.lbs, (np.zeros((1, 3)), [[0, 1]], [[-0.5, 1.5]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "negative"),
        (sk.lbs, (np.zeros((1, 3)), [[0, 1]], [[0.5, 0.4]], np.tile(np.eye(4), (3, 1, 1))), WeightsError, "sum to 0.9, not 1"),
        (sk.lbs, (np.zeros((1, 3)), [[0]], [[1.0]], np.eye(4)), SkinError, r"\(j, 4, 4\).*wrap it"),
        (sk.lbs, (np.zeros((1, 3)), [[0]], [[1.0]], np.zeros((2, 3, 4))), SkinError, r"got shape \(2, 3, 4\)"),
        (sk.lbs, (np.zeros((1, 3)), [[0]], [[1.0]], np.full((1, 4, 4), np.nan)), SkinError, "matrix 0 contains NaN"),
        (sk.lbs, (np.zeros((1, 2)), [[0]], [[1.0]], np.eye(4)[None]), ShapeError, r"vertices: expected shape \(v, 3\)"),
        (sk.lbs, ([[0, np.inf, 0]], [[0]], [[1.0]], np.eye(4)[None]), ShapeError, "vertex 0"),
        (sk.rigid, (np.zeros((2, 3)), [0, 2], np.tile(np.eye(4), (2, 1, 1))), WeightsError, "vertex 1: joint index 2"),
        (sk.rigid, (np.zeros((2, 3)), [[0, 1], [0, 1]], np.tile(np.eye(4), (2, 1, 1))), WeightsError, "one joint per vertex"),
        (sk.rigid, (np.zeros((2, 3)), [0], np.tile(np.eye(4), (2, 1, 1))), WeightsError, "1 rows but there are 2"),
        (sk.lbs_normals, (np.zeros((1, 3)), [[0]], [[1.0]], np.zeros((1, 4))), SkinError, "skin"),
        (sk.lbs, (np.zeros((1, 3)), [[0]], [["a"]], np.eye(4)[None]), WeightsError, "numbers"),
    ],
)
def test_bad_input_raises_a_coursekit_error(fn, args, err, pattern):
    with pytest.raises(err, match=pattern):
        fn(*args)


def test_validate_false_still_guards_the_indices():
    with pytest.raises(WeightsError, match="out of range"):
        sk.lbs(np.zeros((1, 3)), [[7]], [[1.0]], np.eye(4)[None], validate=False)
    with pytest.raises(WeightsError):
        sk.lbs(np.zeros((2, 3)), [[0]], [[1.0]], np.eye(4)[None], validate=False)


def test_empty_mesh():
    out = sk.lbs(np.zeros((0, 3)), np.zeros((0, 4), int), np.zeros((0, 4)), np.eye(4)[None])
    assert out.shape == (0, 3)
