"""Chapter 07's classic figures and what they draw: the UR5's DH table against pytransform3d and the
hand-multiplied home pose, FABRIK's two passes against their definition, the humanoid's two-bone reach
against the course's FK, the pen-down mask of a word, and every figure not blank (pixel variance)."""

from __future__ import annotations

import io
from functools import reduce

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

import coursekit as ck
from coursekit import ik
from coursekit.errors import IKError
from coursekit.viz.figure import figure_png

angles6 = st.lists(st.floats(-np.pi, np.pi, allow_nan=False), min_size=6, max_size=6)


def _pixels(fig) -> np.ndarray:
    img = Image.open(io.BytesIO(figure_png(fig, dpi=60))).convert("L")
    return np.asarray(img, dtype=float)


def _not_blank(fig) -> None:
    """A drawn figure has many grey levels spread widely; a blank one has one."""
    a = _pixels(fig)
    assert a.std() > 10.0
    assert len(np.unique(a)) > 20


# -- the UR5's DH table --------------------------------------------------------------------------


def _classic_row_p3d(a, alpha, d, theta):
    """R_z(theta) T_z(d) T_x(a) R_x(alpha) from pytransform3d's elementary transforms (not coursekit's)."""
    from pytransform3d.rotations import active_matrix_from_angle
    from pytransform3d.transformations import transform_from

    return transform_from(active_matrix_from_angle(2, theta), [0.0, 0.0, d]) @ transform_from(
        active_matrix_from_angle(0, alpha), [a, 0.0, 0.0])


def test_ur5_table_is_universal_robots_published_one():
    # Universal Robots, "DH parameters for calculations of kinematics and dynamics", UR5 (CB3)
    T = ik.UR5_DH_TABLE
    np.testing.assert_array_equal(T[:, 0], [0, -0.425, -0.39225, 0, 0, 0])
    np.testing.assert_array_equal(T[:, 2], [0.089159, 0, 0, 0.10915, 0.09465, 0.0823])
    np.testing.assert_allclose(T[:, 1], [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0])
    assert not T.flags.writeable
    assert ik.ur5_chain().convention == "classic"


def test_ur5_home_pose_is_the_hand_multiplied_product():
    # q = 0: every R_z is I; the x offsets add, d4 and d6 run along -y (alpha1 = pi/2 turns z_1 to -y), d1 up, d5 down
    end = ik.ur5_chain().end_effector(np.zeros(6))
    np.testing.assert_allclose(end, [-0.425 - 0.39225, -(0.10915 + 0.0823), 0.089159 - 0.09465], atol=1e-12)


@given(angles6)
def test_ur5_fk_matches_pytransform3d(q):
    ur5 = ik.ur5_chain()
    want = reduce(np.matmul, [_classic_row_p3d(a, al, d, th + qi) for (a, al, d, th), qi in zip(ur5.table, q)])
    np.testing.assert_allclose(ur5.end_transform(q), want, atol=1e-12)


def test_ur5_hierarchy_and_ik_on_it():
    ur5 = ik.ur5_chain()
    q = np.array([0.5, -1.2, 1.4, -1.8, -1.57, 0.3])
    h, _ = ur5.to_hierarchy()
    K = ck.forward_kinematics(h, ur5.to_revolute().pose(q))
    np.testing.assert_allclose(K[-1], ur5.end_transform(q), atol=1e-12)
    r = ik.solve(ur5, ur5.end_effector(q), method="dls", initial=q + 0.2)
    assert r.converged
    assert np.linalg.norm(ur5.end_effector(r.angles) - ur5.end_effector(q)) <= 1e-6


# -- FABRIK's passes ------------------------------------------------------------------------------


points3 = st.lists(st.tuples(*[st.floats(-2, 2, allow_nan=False)] * 3), min_size=3, max_size=6)


@given(points3, st.tuples(*[st.floats(-3, 3, allow_nan=False)] * 3))
def test_fabrik_passes_keep_the_link_lengths_and_their_anchor(pts, t):
    P = np.array(pts)
    L = np.linalg.norm(np.diff(P, axis=0), axis=1)
    if np.any(L < 1e-3):
        return  # a zero link is refused (tested below); near-zero links make the check ill-conditioned
    F, B = ik.fabrik_passes(P, t)
    np.testing.assert_allclose(F[-1], t)        # forward pass ends on the target ...
    np.testing.assert_allclose(B[0], P[0])      # ... backward pass starts from the base
    np.testing.assert_allclose(np.linalg.norm(np.diff(F, axis=0), axis=1), L, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.diff(B, axis=0), axis=1), L, rtol=1e-9, atol=1e-12)


def test_fabrik_passes_are_solve_s_iterations():
    chain = ik.PlanarChain([1.0, 0.8, 0.6])
    q0, target = np.array([0.3, 0.5, 0.4]), np.array([-0.6, 1.5])
    r = ik.solve(chain, target, method="fabrik", initial=q0, record=True, max_iter=3, tol=1e-14, polish=False)
    P = chain.joint_positions(q0)
    for k in range(1, len(r.history)):
        P = ik.fabrik_passes(P, target)[1]
        np.testing.assert_allclose(chain.joint_positions(r.history[k]), P, atol=1e-9)


def test_fabrik_passes_bad_input():
    with pytest.raises(IKError, match="length 0"):
        ik.fabrik_passes([[0, 0], [0, 0], [1, 0]], [1, 1])
    with pytest.raises(IKError, match="points"):
        ik.fabrik_passes([[0, 0]], [1, 1])
    with pytest.raises(IKError, match="target"):
        ik.fabrik_passes([[0, 0], [1, 0]], [1, 1, 1])


# -- the humanoid's reach --------------------------------------------------------------------------

directions = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2)


@given(directions, st.floats(0.1, 0.5), directions, st.sampled_from(["l", "r"]))
def test_two_bone_limb_reaches_by_fk_with_the_elbow_toward_the_pole(direction, dist, pole, side):
    body = ck.data.humanoid()
    h = body.hierarchy
    names = (f"{side}_shoulder", f"{side}_elbow", f"{side}_hand")
    shoulder = ck.forward_kinematics(h, body.base_pose)[h.index(names[0]), :3, 3]
    u = np.asarray(direction) / np.linalg.norm(direction)
    w = np.asarray(pole) - (np.asarray(pole) @ u) * u
    if np.linalg.norm(w) < 1e-3:
        return  # a pole along the shoulder-target line picks no plane (IKError, tested below)
    target = shoulder + dist * u
    limb = ik.two_bone_limb(h, body.base_pose, *names, target=target, pole=pole)
    K = ck.forward_kinematics(h, limb.pose)              # the course's own FK of the returned local pose
    np.testing.assert_allclose(K, limb.world, atol=1e-12)
    P = K[[h.index(n) for n in names], :3, 3]
    assert limb.result.converged
    np.testing.assert_allclose(P[2], target, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(np.diff(P, axis=0), axis=1), [0.28, 0.25], atol=1e-12)
    # the elbow lies in the plane of the shoulder, the target and the pole, on the pole's side
    assert abs(np.cross(u, w) @ (P[1] - shoulder)) < 1e-9
    assert (P[1] - shoulder) @ w > 0
    # nothing else moved
    other = [i for i in range(len(h)) if h.names[i] not in names]
    np.testing.assert_allclose(K[other], ck.forward_kinematics(h, body.base_pose)[other], atol=1e-12)


def test_two_bone_limb_out_of_reach_and_bad_input():
    body = ck.data.humanoid()
    h, base = body.hierarchy, body.base_pose
    limb = ik.two_bone_limb(h, base, "l_shoulder", "l_elbow", "l_hand", [2.0, 1.47, 0.0], [0, -1, 0])
    assert not limb.result.converged and limb.result.reason.startswith("unreachable")
    with pytest.raises(IKError, match="not a child"):
        ik.two_bone_limb(h, base, "l_shoulder", "r_elbow", "r_hand", [0.3, 1.3, 0.3], [0, -1, 0])
    with pytest.raises(IKError, match="no node"):
        ik.two_bone_limb(h, base, "l_shoulder", "l_elbow", "nope", [0.3, 1.3, 0.3], [0, -1, 0])
    with pytest.raises(IKError, match="pole"):
        ik.two_bone_limb(h, base, "l_shoulder", "l_elbow", "l_hand", [0.5, 1.47, 0.0], [1, 0, 0])
    with pytest.raises(IKError, match="local \\+x"):
        ik.two_bone_limb(h, base, "pelvis", "spine", "chest", [0.0, 1.2, 0.1], [0, 0, 1])
    scaled = base.copy()
    scaled.scale[h.index("chest")] = 2.0
    with pytest.raises(IKError, match="scaled"):
        ik.two_bone_limb(h, scaled, "l_shoulder", "l_elbow", "l_hand", [0.3, 1.3, 0.3], [0, -1, 0])


# -- the word ----------------------------------------------------------------------------------------


def test_word_pen_down_marks_the_strokes():
    kw = dict(points=1210, origin=(-1.1, 0.9), size=0.5)
    path, pen = ik.word_path("hello", **kw), ik.word_pen_down("hello", **kw)
    assert pen.shape == (1210,) and pen.dtype == bool
    strokes = ik.word_strokes("hello", origin=kw["origin"], size=kw["size"])

    def dist_to_strokes(p):
        best = np.inf
        for s in strokes:
            a, b = s[:-1], s[1:]
            t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.maximum(np.einsum("ij,ij->i", b - a, b - a), 1e-300), 0, 1)
            best = min(best, float(np.min(np.linalg.norm(a + t[:, None] * (b - a) - p, axis=1))))
        return best

    d = np.array([dist_to_strokes(p) for p in path])
    assert np.all(d[pen] < 1e-9)                       # every pen-down point lies on a stroke
    assert np.mean(d[~pen] > 1e-3) > 0.9               # pen moves are off the strokes (bar where they cross one)
    assert 0 < np.count_nonzero(~pen) < len(pen) // 2  # the word has moves, and is mostly ink
    with pytest.raises(IKError, match="points"):
        ik.word_pen_down("hello", points=1)


# -- figures --------------------------------------------------------------------------------------


def test_jacobian_columns_figure():
    chain = ik.PlanarChain([1.0, 0.8, 0.64])
    fig = ck.viz.plot_jacobian_columns(chain, [0.4, 0.7, -0.5])
    _not_blank(fig)
    ax = fig.axes[0]
    assert ax.get_xlabel() and ax.get_ylabel()
    fig.canvas.draw()  # the key is below the axes, covering no arrow
    assert ax.get_legend().get_window_extent().y1 < ax.get_window_extent().y0


def test_fabrik_passes_figure():
    fig = ck.viz.plot_fabrik_passes(ik.PlanarChain([1.0, 0.8, 0.6]), [0.3, 0.5, 0.4], [-0.6, 1.5], iterations=2)
    assert len(fig.axes) == 5
    _not_blank(fig)
    assert all(ax.get_xlabel() == "x" and ax.get_ylabel() == "y" for ax in fig.axes)
    # five panels in rows of three: the key sits in the sixth slot, over no panel
    fig.canvas.draw()
    key = fig.legends[0].get_window_extent()
    assert not any(key.overlaps(ax.get_window_extent()) for ax in fig.axes)
    assert len({round(ax.get_position().y0, 3) for ax in fig.axes}) == 2
    with pytest.raises(IKError, match="iterations"):
        ck.viz.plot_fabrik_passes(ik.PlanarChain([1.0]), [0.0], [0.5, 0.5], iterations=9)


def test_dh_frames_figure():
    fig = ck.viz.plot_dh_frames(ik.ur5_chain(), {"home": np.zeros(6), "bent": [0.5, -1.2, 1.4, -1.8, -1.57, 0.3]})
    assert len(fig.axes) == 2
    _not_blank(fig)
    for ax in fig.axes:
        assert ax.get_xlabel() and ax.get_ylabel() and ax.get_zlabel()
        assert len(ax.get_xticks()) <= 6   # few ticks: no overlapping 3D tick labels


def test_limb_reach_figure():
    fig = ck.viz.plot_limb_reach(ck.data.humanoid(), [0.3, 1.35, 0.35], {"down": [0, -1, 0], "back": [0, 0, -1]})
    assert len(fig.axes) == 2
    _not_blank(fig)


def test_chapter07_planar_plots_label_axes_and_show_limit_wedges():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Wedge

    limited = ik.PlanarChain([1.0, 0.8, 0.6], limits=[(-1.2, 2.5), (0.0, 2.4), (-1.5, 1.5)])
    r = ik.solve(limited, [0.4, 1.6], method="ccd", record=True)
    ax = Figure().subplots()
    ck.viz.plot_iterations(limited, r, [0.4, 1.6], ax=ax)
    wedges = [p for p in ax.patches if isinstance(p, Wedge)]
    assert len(wedges) == 3 and all(w.get_alpha() >= 0.25 for w in wedges)
    assert ax.get_xlabel() == "x" and ax.get_ylabel() == "y"
    ax2 = Figure().subplots()
    ck.viz.plot_two_bone(1.0, 0.8, [1.0, 1.0], ax=ax2)
    assert ax2.get_xlabel() == "x" and ax2.get_ylabel() == "y"
    writer = ik.PlanarChain([1.0, 0.8, 0.6])
    kw = dict(points=300, origin=(-1.1, 0.9), size=0.5)
    path = ik.word_path("hello", **kw)
    tr = ik.trace_path(writer, path)
    ax3 = ck.viz.plot_path_trace(writer, path, tr, frame=200, ax=Figure(figsize=(8, 5)).subplots(),
                                 pen_down=ik.word_pen_down("hello", **kw))
    assert ax3.get_xlabel() == "x" and ax3.get_ylabel() == "y"
    _not_blank(ax3.figure)
    # the view frames the word and the arm, so the letters are large (not the whole reach circle)
    assert ax3.get_xlim()[1] - ax3.get_xlim()[0] < 2 * writer.reach


def test_skinned_tube_3d_has_labels_and_few_ticks():
    from matplotlib.figure import Figure

    asset, V, r = ck.viz.ik_skinned_tube([2.0, 1.5, 0.5])
    ax = Figure().add_subplot(projection="3d")
    ck.viz.draw_skinned_tube(ax, V, asset.primitives[0].faces, r, [2.0, 1.5, 0.5])
    assert ax.get_xlabel() and ax.get_ylabel() and ax.get_zlabel()
    assert max(len(ax.get_xticks()), len(ax.get_yticks()), len(ax.get_zticks())) <= 6
