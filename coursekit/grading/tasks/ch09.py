"""Graded tasks of chapter 09, dual quaternions and DQS: encoding, product, transforming a point, the sign check, one skinned vertex."""

from __future__ import annotations

import numpy as np

from ...numbers import DualQuaternion
from ...transforms import dq_from_rotation_translation, quat_from_axis_angle
from ..task import Case, Task

__all__ = ["TASKS", "align_signs_reference", "dqs_vertex_reference"]


def _quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _dq(rng, scale=2.0):
    return dq_from_rotation_translation(_quat(rng), rng.uniform(-scale, scale, 3)) * rng.choice([-1.0, 1.0])


# --- encoding ------------------------------------------------------------------------------------


def _enc(q, t, label):
    q, t = np.asarray(q, float), np.asarray(t, float)
    return Case((q, t), {}, DualQuaternion.from_rotation_translation(q, t).to_array(), label)


def _enc_visible(rng):
    return [
        _enc([1, 0, 0, 0], [2, 0, 0], "no rotation: the dual part is (0, t/2)"),
        _enc(quat_from_axis_angle([0, 0, 1], np.pi / 2), [0, 0, 0], "no translation: the dual part is 0"),
        _enc(quat_from_axis_angle([0, 0, 1], np.pi / 2), [1, 2, 3], "90 degrees about z, then translate"),
    ] + [_enc(_quat(rng), rng.uniform(-3, 3, 3), "random rotation and translation") for _ in range(3)]


def _enc_hidden(rng):
    return [_enc([-1, 0, 0, 0], [1, 1, 1], "w = -1 (the same rotation as w = 1): keep the sign given")] + [
        _enc(_quat(rng), rng.uniform(-10, 10, 3), "random") for _ in range(12)
    ]


def _tr(dq, label):
    dq = np.asarray(dq, float)
    return Case((dq,), {}, DualQuaternion.from_array(dq).to_rotation_translation()[1], label)


def _tr_visible(rng):
    return [
        _tr(dq_from_rotation_translation([1, 0, 0, 0], [2, 0, 0]), "pure translation (2, 0, 0)"),
        _tr(dq_from_rotation_translation(quat_from_axis_angle([1, 0, 0], 2.0), [0, -1, 0.5]), "rotation and translation"),
    ] + [_tr(_dq(rng), "random unit dual quaternion") for _ in range(3)]


def _tr_hidden(rng):
    return [_tr(-dq_from_rotation_translation(quat_from_axis_angle([0, 1, 0], 1.0), [3, 2, 1]), "the negated dual quaternion: same translation")] + [
        _tr(_dq(rng, 10), "random") for _ in range(12)
    ]


# --- product -------------------------------------------------------------------------------------


def _mul(a, b, label):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return Case((a, b), {}, (DualQuaternion.from_array(a) * DualQuaternion.from_array(b)).to_array(), label)


def _mul_visible(rng):
    T = dq_from_rotation_translation([1, 0, 0, 0], [1, 0, 0])
    R = dq_from_rotation_translation(quat_from_axis_angle([0, 0, 1], np.pi / 2), [0, 0, 0])
    return [
        _mul(T, R, "translate after rotating"),
        _mul(R, T, "rotate after translating: not the same (the product does not commute)"),
    ] + [_mul(_dq(rng), _dq(rng), "random unit dual quaternions") for _ in range(3)]


def _mul_hidden(rng):
    return [_mul(rng.normal(size=8), rng.normal(size=8), "general (not unit) dual quaternions") for _ in range(4)] + [
        _mul(_dq(rng), _dq(rng), "random") for _ in range(8)
    ]


# --- transform a point ---------------------------------------------------------------------------


def _pt(dq, p, label):
    dq, p = np.asarray(dq, float), np.asarray(p, float)
    return Case((dq, p), {}, DualQuaternion.from_array(dq).transform_point(p), label)


def _pt_visible(rng):
    return [
        _pt(dq_from_rotation_translation([1, 0, 0, 0], [1, 2, 3]), [0, 0, 0], "the origin goes to t"),
        _pt(dq_from_rotation_translation(quat_from_axis_angle([0, 0, 1], np.pi / 2), [1, 0, 0]), [1, 0, 0], "rotate (1,0,0) to (0,1,0), then add (1,0,0)"),
    ] + [_pt(_dq(rng), rng.uniform(-2, 2, 3), "random") for _ in range(3)]


def _pt_hidden(rng):
    return [_pt(-_dq(rng), rng.uniform(-2, 2, 3), "a negated dual quaternion moves points the same")] + [
        _pt(_dq(rng, 10), rng.uniform(-10, 10, 3), "random") for _ in range(12)
    ]


# --- the sign check and one DQS vertex -----------------------------------------------------------


def align_signs_reference(dual_quaternions, weights):
    """Reference: flip each influence whose real part has a negative dot product with the largest-weight influence's."""
    Q = np.array(dual_quaternions, dtype=float)
    pivot = Q[int(np.argmax(weights)), :4]
    flip = Q[:, :4] @ pivot < 0
    Q[flip] *= -1
    return Q


def dqs_vertex_reference(vertex, dual_quaternions, weights):
    """Reference: DQS of one vertex, via DualQuaternion.blend (sign check against the largest weight)."""
    Qs = [DualQuaternion.from_array(d) for d in np.asarray(dual_quaternions, float)]
    return DualQuaternion.blend(Qs, weights).transform_point(vertex)


def _influences(rng, k, twist=None):
    if twist is None:
        Q = np.stack([_dq(rng) for _ in range(k)])
    else:  # twists about x through the origin, signs random: the candy-wrapper situation
        angles = rng.uniform(0, twist, k)
        Q = np.stack([dq_from_rotation_translation(quat_from_axis_angle([1, 0, 0], a), [0, 0, 0]) for a in angles])
        Q *= rng.choice([-1.0, 1.0], (k, 1))
    w = rng.random(k) + 0.05
    return Q, w / w.sum()


def _align(Q, w, label):
    return Case((np.asarray(Q), np.asarray(w)), {}, align_signs_reference(Q, w), label)


def _align_visible(rng):
    I = dq_from_rotation_translation([1, 0, 0, 0], [0, 0, 0])
    return [
        _align(np.stack([I, -I]), np.array([0.7, 0.3]), "the identity and its negative: flip the second"),
        _align(np.stack([-I, I]), np.array([0.7, 0.3]), "the pivot is the largest weight, not the first influence"),
    ] + [_align(*_influences(rng, 4), "random influences, random signs") for _ in range(3)]


def _align_hidden(rng):
    return [_align(*_influences(rng, 1), "a single influence: nothing to flip")] + [
        _align(*_influences(rng, int(rng.integers(2, 6))), "random") for _ in range(12)
    ]


def _vertex(p, Q, w, label):
    p = np.asarray(p, float)
    return Case((p, np.asarray(Q), np.asarray(w)), {}, dqs_vertex_reference(p, Q, w), label)


def _vertex_visible(rng):
    a = dq_from_rotation_translation([1, 0, 0, 0], [0, 0, 0])
    b = dq_from_rotation_translation(quat_from_axis_angle([1, 0, 0], np.radians(170)), [0, 0, 0])
    return [
        _vertex([0, 1, 0], np.stack([a, b]), [0.5, 0.5], "the candy wrapper's middle ring: half of a 170 degree twist"),
        _vertex([0, 1, 0], np.stack([a, -b]), [0.5, 0.5], "the same with the second sign flipped: the same answer (the sign check)"),
        _vertex(rng.uniform(-1, 1, 3), *_influences(rng, 4), "random influences"),
    ] + [_vertex(rng.uniform(-1, 1, 3), *_influences(rng, 3, twist=2 * np.pi), "random twists, random signs") for _ in range(2)]


def _vertex_hidden(rng):
    one = _dq(rng)
    return [_vertex([1, 2, 3], one[None], [1.0], "a single influence: the rigid transform")] + [
        _vertex(rng.uniform(-2, 2, 3), *_influences(rng, int(rng.integers(2, 5))), "random") for _ in range(6)
    ] + [_vertex(rng.uniform(-2, 2, 3), *_influences(rng, 4, twist=2 * np.pi), "random twists, random signs") for _ in range(6)]


_DQ_REFS = ("coursekit.numbers.DualQuaternion",)

TASKS = [
    Task(
        id="09.dq_from_rotation_translation",
        function="dq_from_rotation_translation",
        title="Encode a rotation and a translation in a unit dual quaternion",
        points=1,
        visible=_enc_visible,
        hidden=_enc_hidden,
        references=_DQ_REFS + ("coursekit.transforms.dq_from_rotation_translation", "coursekit.transforms.dq_from_matrix"),
        hint="real part q; dual part r = 1/2 t q with t = (0, tx, ty, tz) a pure quaternion (Hamilton product, t on the left)",
    ),
    Task(
        id="09.dq_translation",
        function="dq_translation",
        title="Decode the translation of a unit dual quaternion",
        points=1,
        visible=_tr_visible,
        hidden=_tr_hidden,
        references=_DQ_REFS + ("coursekit.transforms.dq_to_rotation_translation", "coursekit.transforms.dq_to_matrix"),
        hint="t = 2 r q*: the vector part of twice the dual part times the conjugate of the real part",
    ),
    Task(
        id="09.dq_multiply",
        function="dq_multiply",
        title="The product of two dual quaternions",
        points=1,
        visible=_mul_visible,
        hidden=_mul_hidden,
        references=_DQ_REFS + ("coursekit.transforms.dq_multiply",),
        hint="(qa + e ra)(qb + e rb) = qa qb + e (qa rb + ra qb), with Hamilton products",
    ),
    Task(
        id="09.dq_transform_point",
        function="dq_transform_point",
        title="Move a point with a unit dual quaternion",
        points=1,
        visible=_pt_visible,
        hidden=_pt_hidden,
        references=_DQ_REFS + ("coursekit.transforms.dq_transform_points", "coursekit.transforms.dq_to_matrix"),
        hint="rotate p by q (q p q*), then add the translation t = 2 r q*",
    ),
    Task(
        id="09.align_signs",
        function="align_signs",
        title="The sign check before blending",
        points=1,
        visible=_align_visible,
        hidden=_align_hidden,
        references=("coursekit.grading.tasks.ch09.align_signs_reference",),
        hint="the pivot is the influence with the largest weight; negate every dual quaternion whose real part has a negative dot product with the pivot's",
        atol=0.0,
        rtol=0.0,
    ),
    Task(
        id="09.dqs_vertex",
        function="dqs_vertex",
        title="Dual quaternion skinning of one vertex",
        points=2,
        visible=_vertex_visible,
        hidden=_vertex_hidden,
        references=_DQ_REFS + ("coursekit.skinning.dqs.dqs", "coursekit.skinning.dqs.dqs_loop", "coursekit.skinning.dqs.dqs_blend",
                               "coursekit.grading.tasks.ch09.dqs_vertex_reference", "coursekit.transforms.dq_normalize"),
        hint="sign check against the largest weight, blend sum(w_i Q_i), divide by |real part|, then transform the vertex",
    ),
]

