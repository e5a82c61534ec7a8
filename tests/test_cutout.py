"""Cut-out rigs: part matrices, controllers, the built-in puppet, and the Godot gBot scene read back."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coursekit.cutout import CutoutRig, SpritePart, pose2d_matrices
from coursekit.data.sheets import numbered_sheet, puppet, walk_cycle_sheet
from coursekit.errors import CutoutError, SpriteError
from coursekit.hierarchy import Hierarchy
from coursekit.io import read_godot_scene

GBOT = "cutout/godot_skeleton2d_gBot/player.tscn"


@settings(max_examples=40, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-7, 7), st.floats(0.1, 3), st.floats(0.1, 3),
       st.floats(-5, 5), st.floats(-5, 5))
def test_pose2d_matrix_by_hand(tx, ty, a, sx, sy, px, py):
    M = pose2d_matrices([tx, ty, a, sx, sy])
    c, s = np.cos(a), np.sin(a)
    x, y = sx * px, sy * py  # scale first, then rotate counter-clockwise, then translate
    expected = np.array([c * x - s * y + tx, s * x + c * y + ty, 0.0, 1.0])
    np.testing.assert_allclose(M @ np.array([px, py, 0.0, 1.0]), expected, atol=1e-9)


def _fk_loop(parents, local):
    world = [None] * len(parents)
    for j, p in enumerate(parents):
        world[j] = local[j] if p < 0 else world[p] @ local[j]
    return np.array(world)


def test_puppet_part_world_matrices_are_joint_times_plane():
    rig = puppet()
    for s in (0.0, 0.4, 1.0, 2.7, 3.9):
        local = pose2d_matrices(rig.local_channels(s))
        K = _fk_loop(rig.hierarchy.parents, local)
        np.testing.assert_allclose(rig.world_matrices(s), K, atol=1e-12)
        for i, part in enumerate(rig.parts):
            j = rig.hierarchy.index(part.joint)
            np.testing.assert_allclose(rig.part_world_matrices(s)[i], K[j] @ part.plane_matrix(), atol=1e-12)
    # the plane's pivot (in default UVs) sits at its joint when the offset is zero
    corners = rig.part_corners(0.0)
    K = rig.world_matrices(0.0)
    for i, part in enumerate(rig.parts):
        j = rig.hierarchy.index(part.joint)
        pivot = corners[i, 0] + part.pivot[0] * (corners[i, 1] - corners[i, 0]) + part.pivot[1] * (corners[i, 3] - corners[i, 0])
        np.testing.assert_allclose(pivot, K[j, :2, 3], atol=1e-9)


def test_puppet_controllers_one_per_animated_part_plus_skeleton():
    rig = puppet()
    animated = [p.name for p in rig.parts if len(p.frames) > 1]
    assert set(rig.part_controllers) == set(animated)
    assert rig.controller_count == len(animated) + 1 == 5
    assert rig.key_poses.shape[0] == 4
    # at integer key parameters the pose is exactly the key pose (Catmull-Rom passes through the keys)
    for k in range(4):
        np.testing.assert_allclose(rig.local_channels(float(k)), rig.key_poses[k], atol=1e-12)
    # parts animate on their own clocks: after 1.3 s the head has blinked on its own timeline
    rig.update(1.22)
    frames = dict(zip([p.name for p in rig.parts], rig.part_frames()))
    head = next(p for p in rig.parts if p.name == "head")
    c = rig.part_controllers["head"]
    assert frames["head"] == head.frames[c.current]
    assert rig.skeleton_controller.time == pytest.approx(0.22)  # 1.22 s on a 1 s loop
    assert c.current == 1  # 1.2 s open, then the first half-closed frame


def test_scaling_a_joint_moves_and_scales_its_children():
    rig = puppet()
    j = rig.hierarchy.index("torso")
    head = rig.hierarchy.index("head")
    keys = rig.key_poses.copy()
    before = rig.world_matrices(0.0)
    rig.key_poses = keys.copy()
    rig.key_poses[:, j, 3:] = (1.0, 0.5)  # squash the torso
    after = rig.world_matrices(0.0)
    # the neck is 72 units up the torso: squashing by 0.5 brings the head 36 units closer (rotated by the torso)
    d_before = np.linalg.norm(before[head, :2, 3] - before[j, :2, 3])
    d_after = np.linalg.norm(after[head, :2, 3] - after[j, :2, 3])
    assert d_after == pytest.approx(0.5 * d_before, rel=0.05)


def test_linear_and_catmull_rom_rigs_agree_on_keys_and_differ_between():
    a, b = puppet("catmull-rom"), puppet("linear")
    np.testing.assert_allclose(a.local_channels(2.0), b.local_channels(2.0), atol=1e-12)
    assert np.abs(a.local_channels(2.5) - b.local_channels(2.5)).max() > 1e-3


def test_bad_rigs_raise():
    asset = numbered_sheet(2, 2, cell=(8, 8))
    h = Hierarchy(["a", "b"], [-1, 0])
    good = np.tile(np.array([0, 0, 0, 1, 1.0]), (4, 2, 1))
    with pytest.raises(CutoutError, match="key_poses"):
        CutoutRig(h, np.zeros((4, 3, 5)), [1, 1, 1, 1])
    with pytest.raises(CutoutError, match="4 key poses but 3"):
        CutoutRig(h, good, [1, 1, 1])
    with pytest.raises(CutoutError, match="joint 'c'"):
        CutoutRig(h, good, [1] * 4, [SpritePart("p", "c", asset.image, asset.sheet)])
    with pytest.raises(SpriteError, match="index 7"):
        SpritePart("p", "a", asset.image, asset.sheet, frames=[0, 7])
    with pytest.raises(CutoutError, match="2 frames but 1 durations"):
        SpritePart("p", "a", asset.image, asset.sheet, frames=[0, 1], durations=[0.1])
    with pytest.raises(SpriteError, match="px"):
        SpritePart("p", "a", walk_cycle_sheet().image, asset.sheet)
    with pytest.raises(CutoutError, match="interpolation"):
        CutoutRig(h, good, [1] * 4, interpolation="bezier")


# ------------------------------------------------------------------------------------------------ gBot


def _independent_bones(text):
    """Bone names and parent names by a regex over the node headers (no coursekit code)."""
    names, parents = [], []
    for m in re.finditer(r'^\[node name="(\w+)" type="Bone2D" parent="([^"]+)"', text, re.M):
        names.append(m.group(1))
        last = m.group(2).rsplit("/", 1)[-1]
        parents.append(None if last == "Skeleton2D" else last)
    return names, parents


def test_gbot_bone_hierarchy_read_back(shared_data):
    path = shared_data / GBOT
    text = path.read_text()
    scene = read_godot_scene(path)
    names, parent_names = _independent_bones(text)
    assert list(scene.hierarchy.names) == names and len(names) == 16
    for j, p in enumerate(scene.hierarchy.parents):
        assert (None if p < 0 else names[p]) == parent_names[j]
    # rest transforms: Transform2D(x.x, x.y, y.x, y.y, o.x, o.y) of RightHand, read independently
    m = re.search(r'name="RightHand".*?\nrest = Transform2D\(([^)]*)\)', text, re.S)
    r = [float(v) for v in m.group(1).split(",")]
    rest = scene.bones[scene.hierarchy.index("RightHand")].rest
    np.testing.assert_allclose(rest[:2, :2], [[r[0], r[2]], [r[1], r[3]]])
    np.testing.assert_allclose(rest[:2, 3], r[4:])
    # bind matrices undo the rest pose: S = K B is the identity in the rest pose
    np.testing.assert_allclose(scene.rest_world() @ scene.bind_matrices(), np.tile(np.eye(4), (16, 1, 1)), atol=1e-9)
    # world rest positions: the sum of rest translations for the unrotated chain Hip -> Chest -> Head
    np.testing.assert_allclose(scene.rest_world()[scene.hierarchy.index("Head"), :2, 3], [-3, -11 - 32 - 160])


def test_gbot_parts_and_animations(shared_data):
    path = shared_data / GBOT
    text = path.read_text()
    scene = read_godot_scene(path)
    poly_names = re.findall(r'^\[node name="(\w+)" type="Polygon2D"', text, re.M)
    assert [p.name for p in scene.parts] == poly_names
    for p in scene.parts:
        assert p.polygon.shape == p.uv.shape and p.weights.shape == (len(p.polygon), 16)
        np.testing.assert_allclose(p.weights.sum(axis=1), 1.0)
    head = next(p for p in scene.parts if p.name == "Head")
    assert np.all(head.weights[:, scene.hierarchy.index("Head")] == 1)
    lib = re.search(r"_data = \{(.*?)\}", text, re.S).group(1)
    assert sorted(scene.animations) == sorted(re.findall(r'&"(\w+)"', lib))
    walk = scene.animations["walk"]
    assert walk.length == 2.4 and walk.loop_mode == 1
    # at a key time the pose takes the key value: the first key of a rotation track
    track = next(t for t in walk.tracks if t.property == "rotation_degrees" and len(t.times) > 1)
    j = scene.hierarchy.index(track.bone)
    local = scene.pose_local("walk", float(track.times[1]))
    angle = np.degrees(np.arctan2(local[j, 1, 0], local[j, 0, 0]))
    assert angle == pytest.approx(track.values[1], abs=1e-4)
    # a vertex bound to one bone moves with that bone's S = K B
    S = scene.skin_matrices("walk", 0.7)
    v = head.rest_vertices()[0]
    expected = (S[scene.hierarchy.index("Head")] @ np.array([*v, 0, 1]))[:2]
    np.testing.assert_allclose(scene.part_vertices("Head", "walk", 0.7)[0], expected)


def test_godot_unsupported_input_raises(shared_data, tmp_path):
    text = (shared_data / GBOT).read_text()
    bad = tmp_path / "bad.tscn"
    bad.write_text("hello")
    with pytest.raises(CutoutError, match="not a Godot text scene"):
        read_godot_scene(bad)
    bad.write_text(text.replace("format=3", "format=2", 1))
    with pytest.raises(CutoutError, match="format 2"):
        read_godot_scene(bad)
    bad.write_text(text.replace('bones = ["Hip", PackedFloat32Array(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)',
                                'bones = ["Tail", PackedFloat32Array(1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)', 1))
    with pytest.raises(CutoutError, match="'Tail', which is not in the skeleton"):
        read_godot_scene(bad)
    bad.write_text(text.replace('tracks/0/type = "value"', 'tracks/0/type = "bezier"', 1))
    scene = read_godot_scene(bad)  # reads; sampling the animation raises
    with pytest.raises(CutoutError, match="track type 'bezier' is not supported"):
        scene.pose_local("fall", 0.1)
    scene.pose_local("walk", 0.1)
    with pytest.raises(CutoutError, match="no animation 'dance'"):
        scene.pose_local("dance")
    bad.write_text(text.replace('"transitions": PackedFloat32Array(1, 1)', '"transitions": PackedFloat32Array(1, 0.5)', 1))
    with pytest.raises(CutoutError, match="eased transitions"):
        read_godot_scene(bad).pose_local("fall", 0.7)
    with pytest.raises(CutoutError, match="cannot read"):
        read_godot_scene(tmp_path / "missing.tscn")


def test_rig_figures_and_puppet_app():
    import coursekit as ck
    from coursekit.viz.widgets.ch02 import PuppetApp

    rig = puppet()
    fig = ck.viz.plot_channel_roles(rig)
    assert len(fig.axes) == 4 and all(len(ax.images) == len(rig.parts) for ax in fig.axes)
    np.testing.assert_array_equal(rig.key_poses, puppet().key_poses)  # plot_channel_roles restores the poses
    app = PuppetApp(dpi=20)
    first = app.image.value
    app.play.value = 4  # 4 ticks of the Play's interval
    assert app.rig.skeleton_controller.time == pytest.approx(4 * app.interval / 1000)
    assert app.time.value == pytest.approx(4 * app.interval / 1000) and app.image.value != first
    app.interpolation.value = "step"
    assert app.rig.interpolation == "step"
    app.time.value = 0.6
    assert app.rig.skeleton_controller.current == 2


def test_gbot_app_and_figure(shared_data):
    import coursekit as ck
    from coursekit.viz.widgets.ch02 import gbot_app

    scene, atlas, credit = ck.data.load_gbot()
    assert "Andreas Esau" in credit
    fig = ck.viz.plot_gbot_poses(scene, atlas, [(None, 0.0), ("run", 0.3)], credit=credit)
    n_sub = sum(len(p.polygons) for p in scene.parts)
    assert [len(ax.images) for ax in fig.axes] == [n_sub, n_sub]  # one clipped, affine-mapped image per sub-polygon
    app = gbot_app()
    app.dpi = 20
    assert app.time.max == scene.animations["walk"].length
    before = app.image.value
    app.time.value = 1.0
    assert app.image.value != before


def test_godot_loop_modes(shared_data):
    scene = read_godot_scene(shared_data / GBOT)
    walk = scene.animations["walk"]
    L = walk.length
    np.testing.assert_allclose(scene.pose_local("walk", 0.7 + 3 * L), scene.pose_local("walk", 0.7), atol=1e-9)
    walk.loop_mode = 2  # pingpong: 0.7 s past the end is 0.7 s before it
    np.testing.assert_allclose(scene.pose_local("walk", L + 0.7), scene.pose_local("walk", L - 0.7), atol=1e-9)
    walk.loop_mode = 0  # no loop: the last keys hold
    np.testing.assert_allclose(scene.pose_local("walk", 10 * L), scene.pose_local("walk", L), atol=1e-9)
    walk.loop_mode = 7
    with pytest.raises(CutoutError, match="loop_mode 7"):
        scene.pose_local("walk", 0.1)
