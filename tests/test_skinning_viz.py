"""Chapters 05/06 figures, scenes updated in place, the apps, and the graded tasks' cases."""

from __future__ import annotations

import io

import numpy as np
import pytest

import coursekit as ck
from coursekit.grading.compare import Raises, compare_values
from coursekit.skinning.measure import blended_normals
from coursekit.viz import render
from coursekit.viz.skinning import SkinnedScene, joint_weights


def test_joint_weights_add_up_to_one_per_vertex():
    c = ck.data.character()
    total = sum(joint_weights(c, j, 0) for j in c.skins[0].joints)
    assert np.allclose(total, 1.0)
    assert np.all(joint_weights(c, "tube_mesh" if "tube_mesh" in c.hierarchy.names else "character_mesh", 0) == 0)


def test_figures_draw():
    t = ck.data.tube(bones=2)
    for fig in (
        ck.viz.plot_frames(t, "bend", (0.0, 1.0), joint="bone_1"),
        ck.viz.plot_methods(t, "bend", 1.0, joint="bone_1"),
        ck.viz.plot_weight_profile(t),
        ck.viz.plot_weight_sums(t, 0.8, "bend", 0.5),
        ck.viz.plot_skinned(ck.data.robot_arm(), "wave", 1.0, method="rigid", joint="elbow"),
    ):
        png = fig._repr_png_()
        assert png[:4] == b"\x89PNG" and len(png) > 5000


def test_matplotlib_scene_updates_in_place():
    r = ck.data.robot_arm()
    sc = SkinnedScene(r, "wave", 0.0, "rigid", "elbow", backend="matplotlib")
    poly, bones = sc.poly, list(sc.bone_artists)
    before = sc.screenshot()
    sc.update(time=1.0)
    assert sc.poly is poly and sc.bone_artists == bones and len(sc.ax.collections) == 2
    after = sc.screenshot()
    assert np.abs(after.astype(float) - before).mean() > 0.1
    assert set(sc.timings) == {"skin", "draw"} and sc.timings["skin"] > 0
    verts = np.asarray(sc.poly.get_paths()[0].vertices) if sc.poly.get_paths() else None
    assert verts is not None


@pytest.fixture(scope="module")
def pv_ok():
    if render.pyvista() is None:
        pytest.skip("VTK cannot render off screen here")
    return True


def test_pyvista_scene_updates_points_not_actors(pv_ok):
    c = ck.data.character()
    sc = SkinnedScene(c, "walk", 0.0, "lbs", "thigh_l", backend="pyvista", window_size=(200, 160))
    mesh, actors = sc.mesh, dict(sc.plotter.actors)
    img0 = sc.screenshot()
    sc.update(time=0.3)
    assert sc.mesh is mesh and dict(sc.plotter.actors).keys() == actors.keys()
    assert all(sc.plotter.actors[k] is v for k, v in actors.items())
    assert np.allclose(sc.mesh.points, c.skinned_positions("walk", 0.3)[0])
    assert sc.mesh_actor.mapper.dataset is sc.mesh  # the rendered mesh is ours, not a copy
    assert np.allclose(sc.mesh.point_data["Normals"], c.skinned_normals("walk", 0.3)[0])  # shading follows
    img1 = sc.screenshot()
    assert np.abs(img1.astype(float) - img0).mean() > 0.05  # the render shows the new points
    sc.update(joint="upper_arm_r")
    assert np.allclose(sc.mesh.point_data["weight"], joint_weights(c, "upper_arm_r", 0))
    assert np.abs(sc.screenshot().astype(float) - img1).mean() > 0.05
    sc.close()


def test_weighted_app_headless():
    pytest.importorskip("ipywidgets")
    from PIL import Image

    app = ck.viz.widgets.ch06.weighted_skinning_app(ck.data.character(), size=(200, 160))
    first = app.image.value
    assert Image.open(io.BytesIO(first)).size[0] > 0
    app.time.value = 0.4
    assert app.image.value != first
    assert "vertices" in app.readout.value and app.timings["total"] > 0
    t0, duration = app.time.value, app.time.max
    app.player.tick(10)  # ten Play ticks that arrived together: 10 / fps seconds on, one redraw
    assert np.isclose(app.time.value, (t0 + 10 / app.fps) % duration)
    app.animation.value = "wave"
    assert app.time.max == pytest.approx(2.0) and app.time.value == 0.0
    app.method.value = "rigid"
    assert app.scene.method == "rigid"
    app.xray.value = True
    assert app.scene.xray
    assert set(app.frame_times()) == {"skin", "draw", "encode", "total"}
    expected = ["rigid", "lbs"] + (["dqs"] if hasattr(ck.skinning, "dqs") else [])
    assert app.methods == expected


def test_rigid_app_defaults():
    pytest.importorskip("ipywidgets")
    app = ck.viz.widgets.ch05.rigid_skinning_app(size=(160, 120))
    assert app.asset.name == "robot_arm" and app.method.value == "rigid" and app.methods == ["rigid", "lbs"]
    assert app.asset.hierarchy.names[app.joint.value] == "elbow"
    tube_app = ck.viz.widgets.ch05.rigid_skinning_app(ck.data.tube(rigid=True), size=(160, 120))
    assert tube_app.asset.name.startswith("tube")


# --------------------------------------------------------------------------------------------------
# graded tasks: cases are consistent, and a typical mistake fails at least one visible case
# --------------------------------------------------------------------------------------------------

TASK_IDS = ["05.skinning_matrices", "05.rigid_skin", "05.rigid_normals",
            "06.lbs", "06.normalize_weights", "06.top_k_weights", "06.skin_normals"]


def _run(task, fn, cases):
    failed = 0
    for case in cases:
        try:
            got = fn(*case.args, **case.kwargs)
        except Exception as e:  # noqa: BLE001 - a case may expect an error
            if isinstance(case.expected, Raises) and any(k.__name__ == case.expected.name for k in type(e).__mro__):
                continue
            failed += 1
            continue
        if isinstance(case.expected, Raises):
            failed += 1
            continue
        try:
            compare_values(case.expected, got, task.atol, task.rtol)
        except AssertionError:
            failed += 1
    return failed


def _mistakes():
    sk = ck.skinning

    def no_translation(V, J, S):
        S = np.asarray(S)[J]
        return np.einsum("vij,vj->vi", S[:, :3, :3], V)

    def normals_as_vectors(N, J, S):
        n = np.einsum("vij,vj->vi", np.asarray(S)[J][:, :3, :3], N)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def lbs_normals_by_inverse_transpose(V, N, J, W, S):  # 06.lbs wants section 6's way 1, not way 2
        return sk.lbs(V, J, W, S), sk.skin_normals(N, J, W, S)

    def global_sum(W):
        return np.asarray(W) / np.sum(W)

    def top_k_unsorted(J, W, k):
        return np.asarray(J)[:, :k], sk.normalize_weights(np.asarray(W)[:, :k])

    def blend_normals_naive(N, J, W, S):
        A = np.einsum("vk,vkij->vij", W, np.asarray(S)[J][:, :, :3, :3])
        n = np.einsum("vij,vj->vi", A, N)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    return {
        "05.skinning_matrices": lambda K, names, joints, B: np.asarray(B) @ np.asarray(K)[..., [list(names).index(j) for j in joints], :, :],
        "05.rigid_skin": lambda X, J, S: np.c_[no_translation(X[:, :3], J, S), X[:, 3]],
        "05.rigid_normals": normals_as_vectors,
        "06.lbs": lbs_normals_by_inverse_transpose,
        "06.normalize_weights": global_sum,
        "06.top_k_weights": top_k_unsorted,
        "06.skin_normals": blend_normals_naive,
    }


@pytest.mark.parametrize("task_id", TASK_IDS)
def test_task_cases(task_id):
    task = ck.grading.get_task(task_id)
    visible, hidden = task.visible_cases(), task.hidden_cases()
    assert len(visible) >= 3 and len(hidden) > len(visible)
    assert all(c.label for c in visible + hidden)
    # the reference passes every case, visible and hidden
    ref = {
        "05.skinning_matrices": lambda K, names, joints, B: np.asarray(K)[..., [ck.Hierarchy(names, [-1] * len(names)).index(j) for j in joints], :, :] @ B,
        "05.rigid_skin": lambda X, J, S: np.c_[ck.skinning.rigid(X[:, :3], J, S) - (1 - X[:, 3:]) * ck.skinning.rigid(0 * X[:, :3], J, S), X[:, 3]],
        "05.rigid_normals": ck.skinning.rigid_normals,
        "06.lbs": lambda V, N, J, W, S: (ck.skinning.lbs(V, J, W, S), blended_normals(N, J, W, S)),
        "06.normalize_weights": ck.skinning.normalize_weights,
        "06.top_k_weights": ck.skinning.top_k_weights,
        "06.skin_normals": ck.skinning.skin_normals,
    }[task_id]
    assert _run(task, ref, visible + hidden) == 0
    assert _run(task, _mistakes()[task_id], visible) > 0
    # and the cases are the same every time (seeded)
    again = task.visible_cases()
    for a, b in zip(visible, again):
        compare_values(a.expected, b.expected) if not isinstance(a.expected, Raises) else None


# --------------------------------------------------------------------------------------------------
# figures: not blank, the rigid bind coloured by joint (categories, no gradient), a key for every colour
# --------------------------------------------------------------------------------------------------


def _pixels(fig):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(fig._repr_png_())).convert("RGB"), dtype=float)


def test_skinning_figures_are_not_blank():
    t = ck.data.tube(bones=2)
    for fig in (ck.viz.plot_frames(ck.data.tube(bones=2, rigid=True), "bend", (0.5, 1.0), method="rigid", joint="bone_1"),
                ck.viz.plot_frames(t, "bend", (0.0, 1.0), joint="bone_1"),
                ck.viz.plot_skinned(ck.data.robot_arm(), "wave", 1.0, method="rigid", joint="elbow")):
        px = _pixels(fig)
        assert px.std() > 20  # a white page has 0; a drawn mesh with axes is far above
        assert (np.abs(px - 255).sum(axis=2) > 30).mean() > 0.03  # at least 3 % of the pixels are not background


@pytest.mark.parametrize("asset, joint", [(ck.data.robot_arm(), "elbow"), (ck.data.tube(bones=2, rigid=True), "bone_1")])
def test_rigid_bind_faces_take_their_joints_colour_not_a_blend(asset, joint):
    from coursekit.viz.skinning import face_joints, joint_palette, vertex_joints

    sc = SkinnedScene(asset, None, 0.0, "rigid", joint, backend="matplotlib")
    faces = sc._faces_mpl
    got = np.asarray(sc.poly.get_facecolor())[:, :3]
    palette = joint_palette(asset)
    fj = face_joints(vertex_joints(asset), faces)
    chosen = asset.hierarchy.index(joint)
    allowed = {n: (c[:3] if n == chosen else c[:3] * 0.55 + 0.45) for n, c in palette.items()}
    want = np.array([allowed[int(n)] for n in fj])
    # matplotlib depth-sorts a 3D collection's faces when drawn: compare the multisets of face colours
    np.testing.assert_allclose(got[np.lexsort(got.T)], want[np.lexsort(want.T)], atol=1e-9)
    # categorical: as many colours as joints with vertices, each face one of them, never an in-between
    assert len(np.unique(np.round(got, 6), axis=0)) == len(np.unique(fj)) == len(palette)
    # the key is a legend of joints, not a colour bar
    assert sc.figure.legends and not [a for a in sc.figure.axes if a.get_label() == "<colorbar>"]
    labels = [t.get_text() for t in sc.figure.legends[0].get_texts()]
    assert joint in labels


def test_weights_get_a_colour_bar_and_one_weight_per_vertex_a_legend():
    fig = ck.viz.plot_methods(ck.data.tube(bones=2), "bend", 1.0, methods=("rigid", "lbs"), joint="bone_1")
    bars = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert len(bars) == 1 and "bone_1" in bars[0].get_ylabel()
    assert len(fig.legends) == 1
    lbs_only = ck.viz.plot_frames(ck.data.tube(bones=2), "bend", (0.0, 1.0), joint="bone_1")
    assert not lbs_only.legends and [a for a in lbs_only.axes if a.get_label() == "<colorbar>"]


def test_a_long_rigid_legend_names_the_highlighted_joint_and_counts_the_rest():
    from coursekit.viz.skinning import _LEGEND_MAX, _legend_entries, _legend_rows

    asset = ck.data.character()
    names = [n for n, _ in _legend_entries(asset)]
    assert len(names) > _LEGEND_MAX  # else this test shows nothing
    for joint in (None, names[0], names[-1]):
        shown, more = _legend_rows(asset, joint)
        assert len(shown) == _LEGEND_MAX and more == len(names) - _LEGEND_MAX
        if joint is not None:
            assert joint in [n for n, _ in shown]
    fig = ck.viz.plot_methods(asset, None, 0.0, methods=("rigid",), joint=names[-1])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert names[-1] in labels and labels[-1] == f"... {len(names) - _LEGEND_MAX} more"
    small, none_left = _legend_rows(ck.data.robot_arm())
    assert none_left == 0 and len(small) == len(_legend_entries(ck.data.robot_arm()))


def test_3d_panels_keep_their_labels_inside_the_figure():
    fig = ck.viz.plot_frames(ck.data.robot_arm(), "wave", (0.0, 1.0, 2.0), method="rigid", joint="elbow")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    for ax in [a for a in fig.axes if a.name == "3d"]:
        for label in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label, ax.title):
            box = label.get_window_extent(renderer)
            assert box.x0 >= 0 and box.x1 <= W and box.y0 >= 0 and box.y1 <= H, label.get_text()
        assert len(ax.get_xticks()) <= 5 and len(ax.get_zticks()) <= 5


def test_pyvista_rigid_scene_colours_cells_by_joint(pv_ok):
    r = ck.data.robot_arm()
    sc = SkinnedScene(r, "wave", 0.0, "rigid", "elbow", backend="pyvista", window_size=(200, 160))
    rgb = sc.mesh.cell_data["joint colour"]
    assert rgb.shape == (sc.mesh.n_cells, 3) and len(np.unique(rgb, axis=0)) == 6
    assert sc.screenshot().std() > 10
    sc.update(method="lbs")  # back to weights: a colour bar, no legend
    assert not sc.categorical and "weight" in sc.mesh.point_data and sc.plotter.scalar_bars
    sc.update(method="rigid")
    assert sc.categorical and not sc.plotter.scalar_bars
    sc.close()


def test_matplotlib_scene_key_follows_the_method():
    sc = SkinnedScene(ck.data.tube(bones=2), "bend", 1.0, "lbs", "bone_1", backend="matplotlib")
    bars = lambda: [a for a in sc.figure.axes if a.get_label() == "<colorbar>"]  # noqa: E731
    assert len(bars()) == 1 and not sc.figure.legends
    sc.update(method="rigid")
    assert not bars() and len(sc.figure.legends) == 1
    faces = np.unique(np.round(np.asarray(sc.poly.get_facecolor())[:, :3], 6), axis=0)
    assert len(faces) == 2  # two joints, two colours, nothing in between
    sc.update(method="lbs")
    assert len(bars()) == 1 and not sc.figure.legends
