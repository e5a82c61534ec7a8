"""coursekit.data.meshes: the built-in tube, robot arm and character are well-formed and move as documented."""

from __future__ import annotations

import numpy as np
import pytest

import coursekit as ck
from coursekit import skinning as sk
from coursekit.data.meshes import box_mesh, tube_mesh
from coursekit.errors import AssetError

BUILTINS = {
    "tube": lambda: ck.data.tube(),
    "tube_rigid": lambda: ck.data.tube(bones=3, rigid=True),
    "tube_5": lambda: ck.data.tube(bones=5, falloff=0.2, rings_per_bone=4, segments=8, caps=False),
    "robot_arm": ck.data.robot_arm,
    "character": ck.data.character,
}


@pytest.mark.parametrize("name", BUILTINS)
def test_well_formed(name):
    a = BUILTINS[name]()
    assert a.animations and a.attribution == "" and a.source == ""
    for prim in a.primitives:
        v = len(prim.positions)
        assert prim.faces.min() >= 0 and prim.faces.max() < v
        assert set(np.unique(prim.faces)) == set(range(v))  # no stray vertices
        sk.validate_weights(prim.joints, prim.weights, len(a.skins[prim.skin].joints), atol=1e-12)
        assert np.allclose(np.linalg.norm(prim.normals, axis=1), 1)
        assert np.allclose(prim.normals, sk.vertex_normals(prim.positions, prim.faces), atol=1e-12)
    # bind pose = base pose: every skinning matrix is the identity at the base pose
    for S in a.skinning_matrices(None):
        assert np.allclose(S, np.eye(4), atol=1e-12)
    for clip in a.animations:
        assert clip.duration > 0
        for track in clip.tracks:
            track.check()


def test_tube_geometry_and_outward_normals():
    a = ck.data.tube(bones=2, length=4.0, radius=0.5, rings_per_bone=8, segments=24, caps=False)
    p = a.primitives[0]
    assert len(p.positions) == 17 * 24 and len(p.faces) == 16 * 24 * 2
    assert np.allclose(np.hypot(p.positions[:, 1], p.positions[:, 2]), 0.5)
    assert np.isclose(p.positions[:, 0].min(), 0) and np.isclose(p.positions[:, 0].max(), 4)
    radial = p.positions * [0, 1, 1]
    assert np.all(np.einsum("vi,vi->v", p.normals, radial) > 0)
    assert a.hierarchy.names == ("bone_0", "bone_1", "tube_mesh")
    capped = ck.data.tube(bones=2, segments=24)
    assert len(capped.primitives[0].positions) == 17 * 24 + 2 * 25


def test_tube_weights_blend_around_the_joint_only():
    a = ck.data.tube(bones=2, length=4.0, falloff=0.3)
    p = a.primitives[0]
    x = p.positions[:, 0]
    w1 = np.where(p.joints == 1, p.weights, 0).sum(1)
    assert np.all(w1[x < 1.0] < 1e-3) and np.all(w1[x > 3.0] > 1 - 1e-3)
    assert np.allclose(w1[np.isclose(x, 2.0)], 0.5)
    assert np.all(np.diff(w1[np.argsort(x)]) >= -1e-12)  # monotone along the tube
    rigid = ck.data.tube(bones=2, rigid=True)
    assert rigid.primitives[0].joints.shape[1] == 1


def test_rigid_tube_bends_exactly_with_its_bones():
    a = ck.data.tube(bones=2, rigid=True, bend=np.pi / 2)
    p = a.primitives[0]
    pos = a.skinned_positions("bend", 1.0)[0]  # peak: bone 1 turned 90 degrees about z at x = 2
    far = p.joints[:, 0] == 1
    rel = p.positions[far] - [2, 0, 0]
    expect = np.c_[-rel[:, 1], rel[:, 0], rel[:, 2]] + [2, 0, 0]
    assert np.allclose(pos[far], expect)
    assert np.allclose(pos[~far], p.positions[~far])
    assert np.allclose(a.skinned_positions("bend", 2.0)[0], p.positions)  # back to rest


def test_twisted_smooth_tube_collapses_at_the_joint_under_lbs():
    # the candy-wrapper effect: half a turn of twist, and the ring at the joint shrinks to the axis
    a = ck.data.tube(bones=2, twist=np.pi, caps=False)
    p = a.primitives[0]
    pos = a.skinned_positions("twist", 1.0)[0]
    at_joint = np.isclose(p.positions[:, 0], 2.0)
    assert np.allclose(np.hypot(pos[at_joint, 1], pos[at_joint, 2]), 0, atol=1e-9)
    far = p.positions[:, 0] > 3.5
    assert np.allclose(np.hypot(pos[far, 1], pos[far, 2]), 0.5, atol=1e-3)


def test_robot_arm_is_a_rigid_bind():
    a = ck.data.robot_arm()
    p = a.primitives[0]
    assert p.joints.shape[1] == 1 and np.all(p.weights == 1)
    for clip in a.animations:
        for t in np.linspace(0, clip.duration, 5):
            assert np.allclose(a.skinned_positions(clip.name, t, "rigid")[0], a.skinned_positions(clip.name, t, "lbs")[0])
    # each box keeps its shape: distances inside a box are preserved
    pos = a.skinned_positions("wave", 1.3)[0]
    box = slice(48, 72)  # the upper arm
    d0 = np.linalg.norm(p.positions[box][:, None] - p.positions[box][None], axis=-1)
    d1 = np.linalg.norm(pos[box][:, None] - pos[box][None], axis=-1)
    assert np.allclose(d0, d1)


def test_robot_grip_steps():
    a = ck.data.robot_arm()
    fl = a.hierarchy.index("finger_l")
    x = [a.pose("grip", t).translation[fl, 0] for t in (0.0, 0.49, 0.5, 0.99, 1.0, 1.49, 1.5)]
    assert x[0] == x[1] == x[6] and x[2] == x[3] == x[4] == x[5] and np.isclose(x[2], x[0] - 0.05)


def test_character_moves_and_stays_sane():
    a = ck.data.character()
    assert a.vertex_count > 1000 and len(a.skins[0].joints) == 17
    rest = a.primitives[0].positions
    assert np.isclose(rest[:, 1].max(), 1.93, atol=0.01) and rest[:, 1].min() > 0
    # the T-pose is symmetric in x
    assert np.isclose(rest[:, 0].min(), -rest[:, 0].max())
    for clip in ("walk", "wave"):
        for t in (0.1, 0.4, 0.8):
            pos = a.skinned_positions(clip, t)[0]
            assert np.all(np.isfinite(pos))
            assert np.linalg.norm(pos - rest, axis=1).max() > 0.05
            assert np.abs(pos).max() < 3
    # the hand raises above the head in "wave"
    hand = a.hierarchy.index("hand_r")
    assert a.world_transforms("wave", 0.5)[hand, 1, 3] > 1.9


def test_tube_mesh_and_box_mesh_inputs():
    with pytest.raises(AssetError, match="rings >= 2"):
        tube_mesh([0, 0, 0], [1, 0, 0], rings=1)
    with pytest.raises(AssetError, match="coincide"):
        tube_mesh([0, 0, 0], [0, 0, 0])
    with pytest.raises(AssetError, match="positive"):
        tube_mesh([0, 0, 0], [1, 0, 0], radius=lambda s: -1.0)
    with pytest.raises(AssetError, match="must exceed"):
        box_mesh([0, 0, 0], [1, 0, 1])
    with pytest.raises(AssetError, match="at least 1 bone"):
        ck.data.tube(bones=0)
    with pytest.raises(AssetError, match="positive"):
        ck.data.tube(radius=0)
    P, F, N = tube_mesh([0, 0, 0], [0, 2, 0], radius=lambda s: 0.2 + 0.1 * s, rings=5, segments=6, caps=False)
    assert np.allclose(np.hypot(P[:, 0], P[:, 2])[-6:], 0.3)
    radial = P * [1, 0, 1]
    assert np.all(np.einsum("vi,vi->v", N, radial) > 0)
