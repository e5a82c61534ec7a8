"""Chapters 03 and 04: the built-in skeletons, their figures and widgets, the graded tasks, and the
shape of the lesson and solution notebooks."""

from __future__ import annotations

import importlib
import json
import pickle
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import HierarchyError, PoseError, ShapeError
from coursekit.grading.compare import Mismatch, Raises

REPO = Path(__file__).resolve().parents[1]
I4 = np.eye(4)


# ---------------------------------------------------------------------------------------------
# skeletons
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("links", [1, 2, 3, 4, 7])
def test_arm_is_straight_along_x_with_its_lengths(links):
    arm = ck.data.arm(links=links)
    assert len(arm) == links + 1
    assert arm.hierarchy.parents.tolist() == list(range(-1, links))
    p = ck.forward_kinematics(arm.hierarchy, arm.base_pose)[:, :3, 3]
    np.testing.assert_allclose(p[:, 1:], 0.0)
    np.testing.assert_allclose(np.diff(p[:, 0]), arm.lengths)
    assert arm.names[-1] == ("hand" if links <= 3 else "tip")


def test_arm_names_and_key_poses():
    arm = ck.data.arm()
    assert arm.names == ("shoulder", "elbow", "wrist", "hand")
    assert list(arm.key_poses) == ["bend", "curl", "reach_up"]
    # reach_up: the shoulder turns 90 degrees, so the whole arm points up +y
    p = ck.forward_kinematics(arm.hierarchy, arm.pose("reach_up"))[:, :3, 3]
    np.testing.assert_allclose(p[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(p[-1, 1], sum(arm.lengths))


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_bent_arm_matches_the_planar_chain_convention(links, seed):
    """Link i points along the sum of the base angles 0..i (chapter 07's PlanarChain)."""
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-np.pi, np.pi, links)
    lengths = rng.uniform(0.2, 2.0, links)
    arm = ck.data.arm(links, lengths=lengths, base_angles=angles)
    p = ck.forward_kinematics(arm.hierarchy, arm.base_pose)[:, :2, 3]
    cum = np.cumsum(angles)
    expected = np.vstack([[0.0, 0.0], np.cumsum(lengths[:, None] * np.c_[np.cos(cum), np.sin(cum)], axis=0)])
    np.testing.assert_allclose(p, expected, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(links=0), "links=0"),
        (dict(links=2.5), "links=2.5"),
        (dict(links=3, lengths=[1, 1]), "must be 3 positive numbers"),
        (dict(links=2, lengths=[1, -1]), "must be 2 positive numbers"),
        (dict(links=2, base_angles=[0, np.nan]), "must be 2 finite angles"),
    ],
)
def test_arm_bad_arguments(kwargs, match):
    with pytest.raises(PoseError, match=match):
        ck.data.arm(**kwargs)


def test_humanoid_t_pose():
    body = ck.data.humanoid()
    assert len(body) == 17
    assert body.hierarchy.roots == (0,) and body.names[0] == "pelvis"
    p = dict(zip(body.names, ck.forward_kinematics(body.hierarchy, body.base_pose)[:, :3, 3]))
    # T-pose: arms straight out at shoulder height, mirror symmetric, feet near the ground
    for side, sign in (("l", 1), ("r", -1)):
        assert p[f"{side}_hand"][1] == pytest.approx(p[f"{side}_shoulder"][1])
        assert sign * p[f"{side}_hand"][0] > sign * p[f"{side}_elbow"][0] > sign * p[f"{side}_shoulder"][0] > 0
        assert p[f"{side}_foot"][1] == pytest.approx(0.05)
    for a, b in (("l_hand", "r_hand"), ("l_foot", "r_foot"), ("l_knee", "r_knee")):
        np.testing.assert_allclose(p[a] * [-1, 1, 1], p[b], atol=1e-12)
    assert 1.5 < p["head"][1] < 1.8
    # limb bones run along the joint's local +x
    K = ck.forward_kinematics(body.hierarchy, body.base_pose)
    for joint, child in (("l_shoulder", "l_elbow"), ("r_shoulder", "r_elbow"), ("l_hip", "l_knee")):
        j, c = body.hierarchy.index(joint), body.hierarchy.index(child)
        bone = K[c, :3, 3] - K[j, :3, 3]
        np.testing.assert_allclose(bone / np.linalg.norm(bone), K[j, :3, 0], atol=1e-12)


def test_humanoid_key_poses():
    body = ck.data.humanoid()
    assert list(body.key_poses) == ["wave", "arms_down", "step", "crouch"]
    K = {k: ck.forward_kinematics(body.hierarchy, body.pose(k))[:, :3, 3] for k in body.key_poses}
    i = body.hierarchy.index
    assert K["wave"][i("r_hand"), 1] > K["wave"][i("head"), 1]  # hand above the head
    assert K["arms_down"][i("l_hand"), 1] < 1.1 and K["arms_down"][i("r_hand"), 1] < 1.1
    assert K["step"][i("l_foot"), 2] > 0.1  # the left foot forward (+z)
    assert abs(K["crouch"][i("l_foot"), 1]) < 0.1  # bent knees still reach the ground
    assert K["crouch"][i("pelvis"), 1] == pytest.approx(0.6)


@pytest.mark.parametrize("make", [ck.data.arm, ck.data.humanoid])
def test_skeleton_key_poses_mean_the_same_in_both_modes(make):
    sk = make()
    for key in sk.key_poses:
        assert sk.pose(key, "concatenate").allclose(sk.pose(key, "add")), key
    ps = sk.pose_set()
    assert ps.key_pose_count == len(sk.key_poses)
    for k, key in enumerate(sk.key_poses):
        assert ps.pose(k).allclose(sk.pose(key))
    state = ck.HierarchyState(sk.hierarchy, ps)
    np.testing.assert_allclose(state.S, np.broadcast_to(I4, state.S.shape), atol=1e-12)
    with pytest.raises(PoseError, match="no key pose 'dance'"):
        sk.pose("dance")


def test_skeleton_delta_helper():
    arm = ck.data.arm()
    d = arm.delta({"elbow": np.pi / 2, 2: -np.pi / 2})
    np.testing.assert_allclose(d.rotation[1], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    np.testing.assert_allclose(d.rotation[2], [np.sqrt(0.5), 0, 0, -np.sqrt(0.5)])
    np.testing.assert_allclose(d.rotation[[0, 3]], [[1, 0, 0, 0]] * 2)
    with pytest.raises(HierarchyError, match="no node named 'knee'"):
        arm.delta({"knee": 1.0})


# ---------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------


def _png_is_not_blank(png: bytes) -> None:
    import io

    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 5, "the figure is (nearly) one flat colour"


def test_plot_skeleton_draws_every_bone_in_every_view():
    body = ck.data.humanoid()
    fig = ck.viz.plot_skeleton(body.hierarchy, body.pose("wave"), body.base_pose, views=("front", "side", "top", "3d"),
                               frames=True, names=True)
    assert len(fig.axes) == 4
    bones = len(body) - 1
    for ax in fig.axes:
        # base bones and joints, current bones and joints, the three frame axes: one line each
        assert len(ax.lines) == 2 + 2 + 3
        line = ax.lines[2]  # the current pose's bones: one segment per bone, split by NaN
        xy = np.column_stack(line.get_data_3d()) if hasattr(line, "get_data_3d") else line.get_xydata()
        assert xy.shape[0] == 3 * bones and np.isnan(xy).any(axis=1).sum() == bones
    _png_is_not_blank(fig._repr_png_())


def test_joint_positions_and_bad_view():
    arm = ck.data.arm()
    p = ck.viz.joint_positions(arm.hierarchy, arm.base_pose)
    np.testing.assert_allclose(p, ck.viz.joint_positions(arm.hierarchy, ck.forward_kinematics(arm.hierarchy, arm.base_pose)))
    with pytest.raises(ShapeError, match="expected a Pose or \\(4, 4, 4\\)"):
        ck.viz.joint_positions(arm.hierarchy, np.eye(4))
    with pytest.raises(ShapeError, match="view: 'back'"):
        ck.viz.plot_skeleton(arm.hierarchy, arm.base_pose, views="back")


def test_show_matrices_marks_identity():
    body = ck.data.humanoid()
    S = ck.HierarchyState(body.hierarchy, body.pose_set()).S
    fig = ck.viz.plot_matrices(S, body.names, select=["pelvis", "l_hip"])
    assert [ax.get_title() for ax in fig.axes] == ["pelvis  (= I)", "l_hip  (= I)"]
    B = ck.bind_pose_matrices(body.hierarchy, body.base_pose)
    fig = ck.viz.plot_matrices(B, body.names, columns=6)
    assert len(fig.axes) == len(body)
    assert fig.axes[0].get_title() == "pelvis"
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts[3] == "0.00" and texts[7] == "-1.00"  # the pelvis's B translates by -1 in y
    _png_is_not_blank(fig._repr_png_())
    with pytest.raises(ShapeError, match="3 names for 17 matrices"):
        ck.viz.plot_matrices(B, ["a", "b", "c"])
    assert len(ck.viz.plot_matrices(np.eye(4)).axes) == 1
    with pytest.raises(ShapeError, match="select: no matrix named 'knee'"):
        ck.viz.plot_matrices(B, body.names, select=["knee"])
    with pytest.raises(ShapeError, match="select: index 40 is out of range for 17 matrices"):
        ck.viz.plot_matrices(B, body.names, select=[40])
    with pytest.raises(ShapeError, match=r"expected \(n, 4, 4\) or \(4, 4\)"):
        ck.viz.plot_matrices(np.eye(3))


def test_identity_deviation_and_its_plot():
    arm = ck.data.arm()
    state = ck.HierarchyState(arm.hierarchy, arm.pose_set())
    np.testing.assert_allclose(ck.viz.identity_deviation(state.S), 0.0, atol=1e-12)
    state.update(arm.key_poses["bend"])
    d = ck.viz.identity_deviation(state.S)
    assert d[0] == pytest.approx(0.0, abs=1e-12) and np.all(d[1:] > 0.1)
    fig = ck.viz.plot_identity_deviation(state.S, arm.names)
    assert len(fig.axes[0].patches) == len(arm)


def test_combine_modes_and_key_pose_figures():
    bent = ck.data.arm(3, base_angles=np.radians([20, 50, -30]))
    d = ck.Pose.identity(4)
    d.translation[1] = [0.3, 0, 0]
    _png_is_not_blank(ck.viz.plot_combine_modes(bent.hierarchy, bent.base_pose, d)._repr_png_())
    fig = ck.viz.plot_key_poses(ck.data.humanoid(), view="side")
    assert [ax.get_title() for ax in fig.axes] == ["base pose", "wave", "arms_down", "step", "crouch"]


# ---------------------------------------------------------------------------------------------
# widgets
# ---------------------------------------------------------------------------------------------


def test_bind_pose_app_redraws_on_every_slider_change():
    import ipywidgets as W

    app = ck.viz.widgets.ch04.bind_pose_app()
    assert isinstance(app.image, W.Image) and app.png[:8] == b"\x89PNG\r\n\x1a\n"
    assert all(isinstance(s, W.IntSlider) for s in app.sliders.values())
    assert "none (base pose: every S = I)" in app.readout.value
    before = app.png
    app.sliders["l_elbow"].value = 45
    after = app.png
    assert after != before
    assert app.image.value == after  # one image, replaced in place
    assert "l_elbow, l_hand" in app.readout.value
    np.testing.assert_allclose(app.state.S[app.skeleton.hierarchy.index("l_shoulder")], I4, atol=1e-12)
    app.sliders["l_elbow"].value = 50
    assert app.png != after  # a small step redraws too
    app.show.value = "pelvis"
    app._on_reset(None)
    assert all(s.value == 0 for s in app.sliders.values())
    np.testing.assert_allclose(app.state.S, np.broadcast_to(I4, app.state.S.shape), atol=1e-12)
    assert "none (base pose" in app.readout.value
    assert "application/vnd.jupyter.widget-view+json" in app._repr_mimebundle_()


def test_bind_pose_app_on_the_arm():
    app = ck.viz.widgets.ch04.bind_pose_app(ck.data.arm(), joints=["shoulder", "elbow"])
    app.sliders["shoulder"].value = 90
    np.testing.assert_allclose(app.state.K[-1, :3, 3], [0, sum(app.skeleton.lengths), 0], atol=1e-12)


def test_combine_app_modes():
    app = ck.viz.widgets.ch03.combine_app()
    assert "the current pose is the base pose" in app.readout.value
    first = app.png
    app.sliders["elbow rot"].value = 30
    assert app.png != first
    assert "apart by 0.000 m" in app.readout.value  # rotations agree in both modes
    app.sliders["elbow dx"].value = 0.3
    assert "apart by 0.000 m" not in app.readout.value
    shown = app.png
    app.mode.value = "add"
    assert app.png != shown
    d = app.delta()
    assert d.translation[1].tolist() == [0.3, 0.0, 0.0]


# ---------------------------------------------------------------------------------------------
# graded tasks
# ---------------------------------------------------------------------------------------------


def _solution_functions():
    """The task functions exactly as solutions/ writes them, executed from the notebooks."""
    funcs = {}
    for nb in ("03_base_pose", "04_bind_pose"):
        data = json.loads((REPO / "solutions" / f"{nb}.ipynb").read_text())
        ns: dict = {}
        for cell in data["cells"]:
            src = "".join(cell["source"])
            if cell["cell_type"] == "code" and src.lstrip().startswith(("def ", "import")):
                exec(compile(src, nb, "exec"), ns)
        funcs[nb[:2]] = ns
    return funcs


SOLUTIONS = _solution_functions()
TASK_IDS = [t for t in ck.grading.all_tasks() if t[:2] in ("03", "04")]
# the tasks a student answers with a function (implement and debug); answer tasks (predictions and the
# graded self-check) commit a value and are tested in tests/test_grading_kinds.py
FUNCTION_TASK_IDS = [t for t in TASK_IDS if ck.grading.get_task(t).kind != "answer"]


def _compare(task, case, actual):
    cmp = case.compare or task.compare
    if cmp is None:
        ck.grading.compare_values(case.expected, actual, task.atol, task.rtol)
    else:
        cmp(case.expected, actual)


def test_at_least_three_tasks_per_chapter():
    assert sum(t.startswith("03.") for t in TASK_IDS) >= 3
    assert sum(t.startswith("04.") for t in TASK_IDS) >= 3


@pytest.mark.parametrize("task_id", FUNCTION_TASK_IDS)
def test_solution_passes_every_visible_and_hidden_case(task_id):
    task = ck.grading.get_task(task_id)
    fn = SOLUTIONS[task_id[:2]][task.function]
    visible, hidden = task.visible_cases(), task.hidden_cases()
    # a debug task shows fewer cases: enough for the bug's symptom, not a tour of the contract
    assert len(visible) >= (4 if task.kind == "implement" else 2) and len(hidden) > len(visible)
    for case in visible + hidden:
        assert case.label
        if isinstance(case.expected, Raises):  # a bad input (a cycle): the solution raises that type
            with pytest.raises(Exception) as err:
                fn(*pickle.loads(pickle.dumps(case.args)), **case.kwargs)
            assert case.expected.name in [k.__name__ for k in type(err.value).__mro__], case.label
            continue
        _compare(task, case, fn(*pickle.loads(pickle.dumps(case.args)), **case.kwargs))


@pytest.mark.parametrize("task_id", TASK_IDS)
def test_cases_are_picklable_and_repeatable(task_id):
    task = ck.grading.get_task(task_id)
    a, b = task.hidden_cases(), task.hidden_cases()
    pickle.dumps(a)
    for x, y in zip(a, b):
        assert x.label == y.label
        _compare(task, x, y.expected)


@pytest.mark.parametrize("task_id", FUNCTION_TASK_IDS)
def test_references_name_real_objects(task_id):
    task = ck.grading.get_task(task_id)
    assert task.references, "each task blocks coursekit's own implementation"
    for dotted in task.references:
        module, _, name = dotted.rpartition(".")
        assert callable(getattr(importlib.import_module(module), name)), dotted


def _fails_somewhere(task, fn) -> bool:
    for case in task.visible_cases():
        try:
            _compare(task, case, fn(*case.args, **case.kwargs))
        except (Mismatch, AssertionError, ValueError, TypeError):
            return True
    return False


def _wrong_fk(parents, local):
    world = np.empty_like(local)
    for n, p in enumerate(parents):
        world[n] = local[n] if p < 0 else local[n] @ world[p]  # parent on the wrong side
    return world


WRONG = {
    "03.local_matrix": lambda t, q, s: np.diag([*s, 1.0]) @ ck.trs_to_matrix(t, q),  # S R T order mixed up
    "03.combine_concatenate": lambda b, d: ck.combine(b, d, "add"),
    "03.combine_add": lambda b, d: ck.combine(b, d, "concatenate"),
    "03.delta_from_pose": lambda b, p: ck.Pose(p.translation - b.translation, p.rotation, p.scale / b.scale),
    "04.forward_kinematics": _wrong_fk,
    "04.bind_pose_matrices": lambda par, L: np.linalg.inv(L),  # inverts the local, not the world matrices
    "04.skinning_matrices": lambda K_a, K_b: np.linalg.inv(K_a) @ K_b,  # pose a undone on the wrong side
    "04.skinning_from_delta": lambda par, L, D: _wrong_fk(par, L @ D) @ np.linalg.inv(_wrong_fk(par, L)),
}


@pytest.mark.parametrize("task_id", sorted(WRONG))
def test_a_typical_mistake_fails_a_visible_case(task_id):
    assert _fails_somewhere(ck.grading.get_task(task_id), WRONG[task_id])


def test_combine_tasks_accept_negated_quaternions():
    task = ck.grading.get_task("03.combine_concatenate")
    case = task.visible_cases()[3]
    got = ck.combine(*case.args)
    task.compare(case.expected, ck.Pose(got.translation, -got.rotation, got.scale))
    with pytest.raises(Mismatch, match="expected a Pose"):
        task.compare(case.expected, (got.translation, got.rotation, got.scale))


def test_delta_from_pose_round_trips_with_combine():
    from coursekit.grading.tasks.ch03 import delta_from_pose

    rng = np.random.default_rng(5)
    for _ in range(10):
        n = int(rng.integers(1, 8))
        base = ck.Pose(rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), rng.uniform(0.5, 2, (n, 3)))
        pose = ck.Pose(rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), rng.uniform(0.5, 2, (n, 3)))
        assert ck.combine(base, delta_from_pose(base, pose)).allclose(pose, atol=1e-10)
        assert delta_from_pose(base, base).allclose(ck.Pose.identity(n), atol=1e-12)


def test_skinning_from_delta_reference_matches_the_state():
    from coursekit.grading.tasks.ch04 import skinning_from_delta

    body = ck.data.humanoid()
    state = ck.HierarchyState(body.hierarchy, body.pose_set())
    for key, delta in body.key_poses.items():
        state.update(delta)
        np.testing.assert_allclose(
            skinning_from_delta(body.hierarchy.parents, body.base_pose.matrices(), delta.matrices()), state.S,
            atol=1e-10, err_msg=key,
        )


def test_check_reports_not_attempted_and_passed(capsys):
    def stub(*args):
        raise NotImplementedError

    ck.grading.check("04.forward_kinematics", stub)
    assert "not attempted" in capsys.readouterr().out
    ck.grading.check("04.forward_kinematics", SOLUTIONS["04"]["forward_kinematics"])
    assert "all 14 visible cases passed" in capsys.readouterr().out


# ---------------------------------------------------------------------------------------------
# notebooks
# ---------------------------------------------------------------------------------------------


def _cells(path):
    return json.loads(path.read_text())["cells"]


@pytest.mark.parametrize("nb", ["03_base_pose", "04_bind_pose"])
def test_solution_notebook_layout(nb):
    cells = _cells(REPO / "solutions" / f"{nb}.ipynb")
    tasks = [t for t in FUNCTION_TASK_IDS if t.startswith(nb[:2])]
    checked = []
    for k, cell in enumerate(cells):
        src = "".join(cell["source"])
        m = re.search(r'ck\.grading\.check\("([\d.\w]+)", (\w+)\)', src)
        if not m:
            continue
        task = ck.grading.get_task(m.group(1))
        assert m.group(2) == task.function
        fn_src = "".join(cells[k - 1]["source"])
        assert fn_src.startswith(f"def {task.function}(")
        assert re.search(r"\n    ### BEGIN SOLUTION\n", fn_src) and re.search(r"\n    ### END SOLUTION", fn_src)
        stub = fn_src.split("### BEGIN SOLUTION")[0]
        assert "'''" in stub or '"""' in stub, "the stub states its contract in a docstring"
        assert cells[k - 2]["cell_type"] == "markdown"
        checked.append(task.id)
        # stored executed: the check cell reports a pass
        # printed (stream) or, in a kernel, displayed (its text/plain is the printed report)
        text = "".join("".join(o.get("text", "") or o.get("data", {}).get("text/plain", "")) for o in cell.get("outputs", []))
        assert "visible cases passed" in text and "FAIL" not in text
    assert sorted(checked) == sorted(tasks)


@pytest.mark.parametrize("nb", ["03_base_pose", "04_bind_pose"])
def test_lesson_notebook_layout(nb):
    cells = _cells(REPO / "notebooks" / f"{nb}.ipynb")
    text = "\n".join("".join(c["source"]) for c in cells)
    # the questions stay in the lesson; their answers are the exercise's graded cells, explained after an attempt
    assert "Learning goals" in text and "Check yourself" in text and "<summary>Answers</summary>" not in text
    assert f"exercises/{nb}.ipynb" in text
    widget = [c for c in cells if "ck.viz.widgets.ch" in "".join(c["source"])]
    assert widget and all("nbval-ignore-output" in c["metadata"].get("tags", []) for c in widget)
    code = [c for c in cells if c["cell_type"] == "code"]
    assert all(c.get("execution_count") for c in code), "stored executed"
    assert not any(o.get("output_type") == "error" for c in code for o in c.get("outputs", []))
    pngs = sum("image/png" in o.get("data", {}) for c in code for o in c.get("outputs", []))
    assert pngs >= 4
    assert max(len("".join(c["source"]).splitlines()) for c in code) <= 15, "long code belongs in coursekit.viz"
