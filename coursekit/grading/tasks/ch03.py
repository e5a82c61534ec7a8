"""Graded tasks of chapter 03, the base pose: convert a pose to a matrix, combine it with a delta in
both meanings, and store a key pose as a delta."""

from __future__ import annotations

from functools import partial

import numpy as np

from ...data import arm, humanoid
from ...hierarchy import Pose, combine
from ...transforms import quat_conjugate, quat_from_axis_angle, quat_multiply, quat_rotate, trs_to_matrix
from ..answers import Choice, Vector, question
from ..compare import Mismatch, compare_values
from ..task import Case, Task

__all__ = ["TASKS", "delta_from_pose", "compare_pose"]

_ATOL, _RTOL = 1e-8, 1e-6


def compare_pose(expected: Pose, actual) -> None:
    """Compare Poses channel by channel, treating the quaternions q and -q as the same rotation."""
    if not all(hasattr(actual, a) for a in ("translation", "rotation", "scale")):
        raise Mismatch(f"result: expected a Pose (ck.Pose(translation, rotation, scale)), got {type(actual).__name__}")
    compare_values(expected.translation, actual.translation, _ATOL, _RTOL, "result.translation")
    compare_values(expected.scale, actual.scale, _ATOL, _RTOL, "result.scale")
    q = np.asarray(actual.rotation, dtype=float)
    if q.shape == expected.rotation.shape:
        q = np.where(np.sum(q * expected.rotation, axis=-1, keepdims=True) < 0, -q, q)
    compare_values(expected.rotation, q, _ATOL, _RTOL, "result.rotation (up to sign)")


def delta_from_pose(base: Pose, pose: Pose) -> Pose:
    r"""The delta that turns ``base`` into ``pose`` under ``combine(..., mode="concatenate")``.

    Inverts :func:`coursekit.combine` channel by channel:

    .. math:: t_d = S_b^{-1} R_b^{-1} (t - t_b),\qquad q_d = q_b^{*}\,q,\qquad s_d = s \oslash s_b

    Parameters
    ----------
    base, pose : Pose
        Same node count; ``base`` has no zero scale.

    Returns
    -------
    delta : Pose
    """
    t = quat_rotate(quat_conjugate(base.rotation), pose.translation - base.translation) / base.scale
    q = quat_multiply(quat_conjugate(base.rotation), pose.rotation)
    return Pose(t, q, pose.scale / base.scale)


# --------------------------------------------------------------------------------------------------
# random inputs
# --------------------------------------------------------------------------------------------------


def _unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _pose(rng, n, uniform_scale=False, unit_scale=False):
    if unit_scale:
        s = np.ones((n, 3))
    elif uniform_scale:
        s = np.repeat(rng.uniform(0.5, 2.0, (n, 1)), 3, axis=1)
    else:
        s = rng.uniform(0.5, 2.0, (n, 3))
    return Pose(np.round(rng.uniform(-1, 1, (n, 3)), 3), _unit(rng, n), np.round(s, 3))


def _turned_node(scale=1.0):
    """One node at the origin, turned 90 degrees about z, with uniform ``scale``."""
    return Pose(np.zeros((1, 3)), quat_from_axis_angle([0, 0, 1], np.pi / 2)[None], np.full((1, 3), scale))


def _bent_arm():
    return arm(3, base_angles=np.radians([20.0, 50.0, -30.0]))


# --------------------------------------------------------------------------------------------------
# 03.local_matrix
# --------------------------------------------------------------------------------------------------


# Case groups (partial credit). Every group has visible cases, so that the check cell shows each kind,
# and hidden cases drawn from the grader's secret, so that no answer can be a table of known inputs.
_UNIT, _SCALED = "rotation and translation, unit scale", "non-uniform and mirrored scale"
_STILL, _MOVING = "deltas that only rotate (or scale)", "deltas that translate"
_ROTATED, _MOVED = "poses that differ from the base by a rotation", "poses that move or scale: back into the base frame"


def _local_case(t, q, s, label, hint=None):
    t, q, s = (np.asarray(x, dtype=float) for x in (t, q, s))
    return Case(args=(t, q, s), expected=trs_to_matrix(t, q, s), label=label, hint=hint,
                group=_UNIT if np.allclose(s, 1) else _SCALED)


def _local_random(rng, n, scaled, label):
    return [_local_case(rng.uniform(-3, 3, 3), _unit(rng, 1)[0], rng.uniform(0.2, 3, 3) if scaled else np.ones(3), f"{label} {k}")
            for k in range(n)]


def _local_visible(rng):
    cases = [
        _local_case([0, 0, 0], [1, 0, 0, 0], [1, 1, 1], "identity pose: the identity matrix"),
        _local_case([1, 2, 3], [1, 0, 0, 0], [1, 1, 1], "translation only", "the translation goes in the last column"),
        _local_case([0, 0, 0], quat_from_axis_angle([0, 0, 1], np.pi / 2), [1, 1, 1], "90 degrees about z"),
        _local_case([0, 0, 0], [1, 0, 0, 0], [2, 3, 4], "scale only"),
        _local_case([0.5, 0, 0], quat_from_axis_angle([0, 0, 1], np.pi / 2), [2, 1, 1],
                    "scale, then rotate, then translate",
                    "M = T R S: scale first (the columns of R times s), then rotate, then translate"),
    ]
    return cases + _local_random(rng, 1, False, "random rigid pose") + _local_random(rng, 2, True, "random pose")


def _local_hidden(rng):
    cases = [
        _local_case([0, 0, 0], quat_from_axis_angle([1, 1, 1], np.pi), [1, 1, 1], "half turn about a diagonal"),
        _local_case([1, -1, 0], [0, 0, 0, 1], [1, 1, 1], "half turn about z, stored as (0, 0, 0, 1)"),
        _local_case([0, 0, 0], [1, 0, 0, 0], [-1, 1, 1], "a mirror (negative x scale)"),
        _local_case(rng.uniform(-3, 3, 3), _unit(rng, 1)[0], rng.uniform(0.5, 2, 3) * [1, -1, 1], "a random mirrored pose"),
    ]
    return cases + _local_random(rng, 4, False, "random rigid pose") + _local_random(rng, 6, True, "random pose")


# --------------------------------------------------------------------------------------------------
# 03.combine_concatenate and 03.combine_add
# --------------------------------------------------------------------------------------------------


def _combine_cases(rng, mode, hidden):
    cases = []

    def add(base, delta, label, hint=None):
        group = _MOVING if np.any(delta.translation != 0) else _STILL
        cases.append(Case(args=(base, delta), expected=combine(base, delta, mode), label=label, hint=hint, group=group))

    a = _bent_arm()
    n = len(a)
    add(a.base_pose, Pose.identity(n), "bent arm, identity delta: the base pose itself",
        "the identity delta (t = 0, q = (1, 0, 0, 0), s = 1) must give the base pose back")
    d = Pose.identity(n)
    d.rotation[1] = quat_from_axis_angle([0, 0, 1], np.radians(40))
    add(a.base_pose, d, "bent arm, elbow rotated 40 degrees")
    base = _turned_node()
    d = Pose.identity(1)
    d.rotation[0] = quat_from_axis_angle([1, 0, 0], np.pi / 2)
    add(base, d, "base 90 degrees about z, delta 90 degrees about x: the delta turns about the node's own x (now the parent's y)",
        "the delta acts in the node's own base frame, after the base rotation has turned its axes")
    d = Pose.identity(n)
    d.translation[1] = [0.3, 0.0, 0.0]
    hint = ("concatenate: the delta's translation is measured in the node's own base frame"
            if mode == "concatenate" else "add: the delta's translation is measured in the parent's frame")
    add(a.base_pose, d, "bent arm, elbow translated by (0.3, 0, 0)", hint)
    base = Pose.identity(1)
    base.scale[0] = [2.0, 1.0, 1.0]
    d = Pose.identity(1)
    d.translation[0] = [0.5, 0.0, 0.0]
    hint = ("concatenate: the base scale stretches the delta's translation before the base rotation turns it, "
            "t = t_b + R_b (s_b * t_d)" if mode == "concatenate"
            else "add: the base scale does not touch the delta's translation, t = t_b + t_d")
    add(base, d, "base scaled 2 along x, delta translated by (0.5, 0, 0)", hint)
    rounds = 8 if hidden else 2
    for k in range(rounds):
        nn = int(rng.integers(1, 9))
        add(_pose(rng, nn, uniform_scale=k % 2 == 0), _pose(rng, nn), f"random {nn}-node poses (case {k})")
    for k in range(4 if hidden else 1):
        nn = int(rng.integers(1, 9))
        delta = _pose(rng, nn)
        delta.translation[:] = 0.0
        add(_pose(rng, nn), delta, f"random {nn}-node poses, a delta without translation (case {k})")
    if hidden:
        h = humanoid()
        for key, delta in h.key_poses.items():
            add(h.base_pose, delta, f"humanoid key pose {key!r}")
        base = _pose(rng, 4)
        add(base, Pose.identity(4), "non-uniform base scale, identity delta")
    return cases


def _cat_visible(rng):
    return _combine_cases(rng, "concatenate", False)


def _cat_hidden(rng):
    return _combine_cases(rng, "concatenate", True)


def _add_visible(rng):
    return _combine_cases(rng, "add", False)


def _add_hidden(rng):
    return _combine_cases(rng, "add", True)


# --------------------------------------------------------------------------------------------------
# 03.delta_from_pose
# --------------------------------------------------------------------------------------------------


def _delta_cases(rng, hidden):
    cases = []

    def add(base, pose, label, hint=None):
        same = np.array_equal(base.translation, pose.translation) and np.array_equal(base.scale, pose.scale)
        cases.append(Case(args=(base, pose), expected=delta_from_pose(base, pose), label=label, hint=hint,
                          group=_ROTATED if same else _MOVED))

    a = _bent_arm()
    add(a.base_pose, a.base_pose, "the base pose itself: the identity delta",
        "a pose equal to the base pose is stored as the identity delta")
    add(a.base_pose, a.pose("bend"), "bent arm, key pose 'bend'")
    base = _turned_node()
    turned = Pose(np.zeros((1, 3)), quat_multiply(base.rotation, quat_from_axis_angle([1, 0, 0], np.pi / 2)[None]), np.ones((1, 3)))
    add(base, turned, "base 90 degrees about z, then 90 degrees about the node's own x: the delta is about x",
        "the delta's rotation is in the node's base frame: undo the base rotation on the correct side")
    p = a.base_pose.copy()
    p.translation[1] += [0.2, 0.1, 0.0]
    add(a.base_pose, p, "bent arm, elbow moved in its parent's frame",
        "the translation difference must be taken back into the node's base frame: its rotation and its scale")
    for k in range(8 if hidden else 2):
        nn = int(rng.integers(1, 9))
        add(_pose(rng, nn), _pose(rng, nn), f"random {nn}-node poses (case {k})")
    for k in range(4 if hidden else 1):
        nn = int(rng.integers(1, 9))
        base = _pose(rng, nn)
        add(base, Pose(base.translation, _unit(rng, nn), base.scale), f"random {nn}-node pose, rotated only (case {k})")
    if hidden:
        h = humanoid()
        for key in h.key_poses:
            add(h.base_pose, h.pose(key), f"humanoid key pose {key!r}")
    return cases


TASKS = [
    Task(
        id="03.local_matrix",
        function="local_matrix",
        points=1,
        title="pose to local matrix T R S",
        visible=_local_visible,
        hidden=_local_hidden,
        groups=((_UNIT, 0.5), (_SCALED, 0.5)),
        references=(
            "coursekit.transforms.trs_to_matrix",
            "coursekit.trs_to_matrix",
            "coursekit.hierarchy.local_matrices",
            "coursekit.local_matrices",
        ),
        hint="scale first along the node's own axes, then rotate, then translate; a non-uniform scale shows the order (lesson, section 1)",
    ),
    Task(
        id="03.combine_concatenate",
        function="combine_concatenate",
        points=2,
        title="combine as concatenation",
        visible=_cat_visible,
        hidden=_cat_hidden,
        groups=((_STILL, 1), (_MOVING, 1)),
        references=("coursekit.hierarchy.combine", "coursekit.combine"),
        compare=compare_pose,
        hint="concatenation is the product of the two local matrices, base on the left: the delta's translation lives in "
        "the node's base frame (lesson, section 4)",
    ),
    Task(
        id="03.combine_add",
        function="combine_add",
        points=1,
        title="combine by adding components",
        visible=_add_visible,
        hidden=_add_hidden,
        groups=((_STILL, 0.5), (_MOVING, 0.5)),
        references=("coursekit.hierarchy.combine", "coursekit.combine"),
        compare=compare_pose,
        hint="each channel on its own, so that the identity delta changes nothing; rotations still compose in the same "
        "order as concatenation (lesson, section 4)",
    ),
    Task(
        id="03.delta_from_pose",
        function="delta_from_pose",
        points=2,
        title="store a key pose as a delta",
        visible=partial(_delta_cases, hidden=False),
        hidden=partial(_delta_cases, hidden=True),
        groups=((_ROTATED, 1), (_MOVED, 1)),
        references=("coursekit.grading.tasks.ch03.delta_from_pose",),
        compare=compare_pose,
        hint="invert concatenation channel by channel, undoing the base on the side it was applied; the base pose "
        "itself gives the identity delta (lesson, sections 2 and 4)",
    ),
]


# --------------------------------------------------------------------------- debug, predict, self-check
# (issue 14). The answers are computed here with coursekit's reference, never typed in.

_DEBUG_SYMPTOM = ("a delta about the same axis as the base rotation comes out right, but a delta about another axis turns "
                  "the node about the parent's axis instead of the node's own (lesson, section 4)")


def _rot_case(qb, qd, label):
    qb, qd = np.asarray(qb, dtype=float), np.asarray(qd, dtype=float)
    return Case((qb, qd), {}, quat_multiply(qb, qd), label)


def _rot_visible(rng):
    z = quat_from_axis_angle([0, 0, 1], np.radians([30.0, 90.0]))
    return [_rot_case(z[:1], z[1:], "base and delta about z: planar rotations commute"),
            _rot_case(quat_from_axis_angle([0, 0, 1], np.pi / 2)[None], quat_from_axis_angle([1, 0, 0], np.pi / 2)[None],
                      "base 90 degrees about z, delta 90 degrees about x"),
            _rot_case(_unit(rng, 3), _unit(rng, 3), "3 random nodes")]


def _rot_hidden(rng):
    return [_rot_case(_unit(rng, n), _unit(rng, n), f"{n} random nodes") for n in rng.integers(1, 9, 10)]


def _predict_offset():
    base = _turned_node(2.0)
    delta = Pose.identity(1)
    delta.translation[0] = (1.0, 0.0, 0.0)
    return np.round(combine(base, delta, "concatenate").translation[0], 12)


def _both_modes():
    base = _turned_node()
    delta = Pose.identity(1)
    delta.translation[0] = (1.0, 0.0, 0.0)
    return np.round(np.array([combine(base, delta, mode).translation[0] for mode in ("concatenate", "add")]), 12)


def _identity_choice():
    a = _bent_arm()
    same = [combine(a.base_pose, Pose.identity(len(a)), mode).allclose(a.base_pose) for mode in ("concatenate", "add")]
    return "a" if all(same) else "b"


def _straight_arm_choice():
    """"c" if no delta tells the modes apart on the straight arm (random deltas, by coursekit), else "a"."""
    straight = arm(3)
    rng = np.random.default_rng(3)
    deltas = [_pose(rng, len(straight)) for _ in range(5)]
    same = all(combine(straight.base_pose, d, "concatenate").allclose(combine(straight.base_pose, d, "add")) for d in deltas)
    return "c" if same else "a"


def _answer_tasks():
    return [
        question("03.predict_offset", "Predict: where a delta translation moves a turned, scaled node", Vector((3,)),
                 _predict_offset(), points=1, difficulty=2, minutes=5, label="the node's translation in its parent's frame",
                 explanation="Concatenation measures the delta in the node's base frame: (1, 0, 0) is scaled by 2, then turned "
                             "90 degrees about z, to (0, 2, 0), and added to the base translation (0, 0, 0). Lesson, section 4."),
        question("03.self_identity", "Check yourself 1: the identity delta",
                 Choice({"a": "the base pose, in both modes", "b": "the base pose under concatenate only",
                         "c": "the identity pose (every node at the origin)"}), _identity_choice(), minutes=2,
                 explanation="The base pose, in both modes: that delta is the identity."),
        question("03.self_straight_arm", "Check yourself 2: concatenate and add on the straight arm",
                 Choice({"a": "yes, a delta that translates", "b": "yes, a delta that rotates",
                         "c": "no: the modes differ only through the node's own base rotation and scale, which are the identity "
                              "on every joint of the straight arm"}), _straight_arm_choice(), difficulty=2,
                 explanation="No. The modes differ only through the node's own base rotation R_b and scale s_b, and the straight "
                             "arm has R_b = I, s_b = 1 on every joint."),
        question("03.self_scales_multiply", "Check yourself 3: why add multiplies scales",
                 Choice({"a": "multiplying is faster than adding",
                         "b": "so that the identity delta (s_d = 1) leaves the scale alone; with addition the identity would be "
                              "s_d = 0, which elsewhere means collapse the node",
                         "c": "because scales are stored as logarithms"}), "b", minutes=2,
                 explanation="So that the identity delta (s_d = 1) leaves the scale alone; with addition the identity would be "
                             "s_d = 0, which elsewhere means 'collapse the node'."),
        question("03.self_both_modes", "Check yourself 4: a delta translation under each mode", Vector((2, 3)), _both_modes(),
                 difficulty=2, minutes=4, label="rows: the move under concatenate, then under add",
                 explanation="Concatenate: by R_b (1, 0, 0) = (0, 1, 0), along the parent's y. Add: by (1, 0, 0), along the "
                             "parent's x."),
    ]


TASKS += [
    Task(
        id="03.combine_rotations",
        function="combine_rotations",
        kind="debug",
        title="Debug: the combined rotations of a pose",
        points=1,
        difficulty=2,
        minutes=8,
        visible=_rot_visible,
        hidden=_rot_hidden,
        references=("coursekit.hierarchy.combine", "coursekit.combine"),
        hint=_DEBUG_SYMPTOM,
    ),
    *_answer_tasks(),
]

for _task, (_difficulty, _minutes) in zip(TASKS[:4], [(1, 8), (2, 12), (1, 6), (3, 15)]):
    _task.difficulty, _task.minutes = _difficulty, _minutes
