"""Graded tasks of chapter 04, bind pose matrices: forward kinematics of a hierarchy listed in any order, the
bind pose matrices B, the skinning matrices from one pose to another, and the whole update from a delta."""

from __future__ import annotations

from functools import partial

import numpy as np

from ...data import arm, humanoid
from ...errors import HierarchyError
from ...hierarchy import Hierarchy, Pose, forward_kinematics
from ..answers import Choice, Vector, question
from ..compare import Raises
from ..task import Case, Task

__all__ = ["TASKS", "forward_kinematics_any_order", "parents_first_order", "skinning_from_delta",
           "skinning_matrices_between"]


def _hier(parents) -> Hierarchy:
    parents = [int(p) for p in parents]
    return Hierarchy([f"n{i}" for i in range(len(parents))], parents)


def parents_first_order(parents) -> np.ndarray:
    """The nodes of a hierarchy given in any order, reordered so that every parent comes before its children.

    Breadth first from the roots (parent -1), so the order is stable: a hierarchy already listed parents first
    keeps the roots first and each level in index order.

    Parameters
    ----------
    parents : (n,) int
        ``parents[i]`` is node i's parent, -1 for a root; a parent may be listed after its child.

    Returns
    -------
    order : (n,) int
        ``order[k]`` is the node solved k-th.

    Raises
    ------
    HierarchyError
        A ValueError naming a node on a cycle (a node that is its own ancestor), or a parent out of range.
    """
    parents = np.asarray(parents, dtype=int)
    n = len(parents)
    bad = np.flatnonzero((parents < -1) | (parents >= n))
    if bad.size:
        raise HierarchyError(f"node {int(bad[0])}: parent {int(parents[bad[0]])} is out of range; use -1 for a root or 0..{n - 1}")
    order = list(np.flatnonzero(parents < 0))
    for node in order:  # the list grows while it is read: breadth first
        order.extend(int(c) for c in np.flatnonzero(parents == node) if c != node)
    if len(order) < n:
        # every node left out has a parent chain that never reaches a root: after n steps up it is on the cycle
        node = int(np.setdiff1d(np.arange(n), order)[0])
        for _ in range(n):
            node = int(parents[node])
        raise HierarchyError(f"node {node} is its own ancestor (a cycle through its parents): no order solves its parents first")
    return np.asarray(order, dtype=int)


def forward_kinematics_any_order(parents, local) -> np.ndarray:
    r"""World matrices of a hierarchy whose nodes are listed in any order, for one frame or many.

    .. math:: {}^{world}T_n = {}^{world}T_{parent(n)}\;{}^{parent}T_n

    solved in :func:`parents_first_order` by coursekit's :func:`~coursekit.hierarchy.forward_kinematics`,
    then put back in the given order.

    Parameters
    ----------
    parents : (n,) int
        -1 for a root; any order.
    local : (n, 4, 4) or (f, n, 4, 4) float

    Returns
    -------
    world : float, the shape of ``local``

    Raises
    ------
    HierarchyError
        If the parents have a cycle (the message names a node on it).
    """
    parents = np.asarray(parents, dtype=int)
    order = parents_first_order(parents)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    p = parents[order]
    solved = forward_kinematics(_hier(np.where(p < 0, -1, rank[np.maximum(p, 0)])), np.asarray(local)[..., order, :, :])
    world = np.empty_like(solved)
    world[..., order, :, :] = solved
    return world


def skinning_matrices_between(K_a, K_b) -> np.ndarray:
    r"""The matrices that carry a mesh already skinned at pose a to pose b, per joint.

    .. math:: S_b\,S_a^{-1} = K_b B\,(K_a B)^{-1} = K_b\,K_a^{-1}

    Parameters
    ----------
    K_a : (..., n, 4, 4) float
        World matrices of pose a.
    K_b : (..., n, 4, 4) float
        World matrices of pose b; leading axes broadcast with those of ``K_a``.

    Returns
    -------
    M : (..., n, 4, 4) float
    """
    return np.asarray(K_b, dtype=float) @ np.linalg.inv(np.asarray(K_a, dtype=float))


def skinning_from_delta(parents, base_local, delta_local) -> np.ndarray:
    r"""Skinning matrices for a delta concatenated onto the base pose, from matrices alone.

    .. math:: L_n = L_{n,base}\,D_n,\quad K = \operatorname{FK}(L),\quad B = \operatorname{FK}(L_{base})^{-1},\quad S = K B

    Parameters
    ----------
    parents : (n,) int
    base_local, delta_local : (n, 4, 4) float

    Returns
    -------
    S : (n, 4, 4) float
    """
    h = _hier(parents)
    K = forward_kinematics(h, np.asarray(base_local) @ np.asarray(delta_local))
    return K @ np.linalg.inv(forward_kinematics(h, np.asarray(base_local)))


# Case groups (partial credit). Every group has visible cases, so that the check cell shows each kind,
# and hidden cases drawn from the grader's secret, so that no answer can be a table of known inputs.
_TREE, _FOREST = "one root", "a forest: several roots"
_RIGID, _SCALED = "rigid base poses", "scaled base poses (not rigid)"
_ORDERED, _ANY_ORDER, _FK_FRAMES = ("parents listed before their children", "parents in any order; a cycle raises ValueError",
                                    "a leading frames axis, (f, n, 4, 4)")
_ONE_FRAME, _FRAMES = "one pose a and one pose b, (n, 4, 4)", "many frames at once, (f, n, 4, 4)"


def _random_parents(rng, n, forest=False):
    """Parents before children; a forest has at least two roots (n >= 2)."""
    lo = -1 if forest else 0
    parents = np.array([-1] + [int(rng.integers(lo, i)) for i in range(1, n)], dtype=int)
    if forest and n >= 2 and np.sum(parents < 0) < 2:
        parents[int(rng.integers(1, n))] = -1
    return parents


def _roots_group(parents) -> str:
    return _FOREST if np.sum(np.asarray(parents) < 0) > 1 else _TREE


def _random_local(rng, n, scale=True):
    q = rng.normal(size=(n, 4))
    s = rng.uniform(0.6, 1.6, (n, 3)) if scale else np.ones((n, 3))
    return Pose(rng.uniform(-1, 1, (n, 3)), q, s).matrices()


def _skeleton_cases(make):
    out = []
    for sk in (arm(3), arm(5, base_angles=np.radians([10, 20, -30, 40, 0])), humanoid()):
        out.append(make(sk))
    return out


# --------------------------------------------------------------------------------------------------
# 04.forward_kinematics
# --------------------------------------------------------------------------------------------------


def _listed_parents_first(parents) -> bool:
    return all(p < i for i, p in enumerate(parents))


def _fk_case(parents, local, label, hint=None):
    parents = np.asarray(parents, dtype=int)
    try:
        expected = forward_kinematics_any_order(parents, local)
    except HierarchyError:
        expected = Raises(ValueError)
    if np.ndim(local) == 4:
        assert _listed_parents_first(parents), "the frames group tests the frames axis alone"
        group = _FK_FRAMES
    else:
        group = _ORDERED if _listed_parents_first(parents) else _ANY_ORDER
    return Case(args=(parents, local), expected=expected, label=label, hint=hint, group=group)


def _relabel(parents, perm):
    """The same hierarchy with node ``perm[k]`` listed k-th (and its local matrices moved along)."""
    parents = np.asarray(parents, dtype=int)
    new_index = np.empty_like(perm)
    new_index[perm] = np.arange(len(perm))
    p = parents[perm]
    return np.where(p < 0, -1, new_index[np.maximum(p, 0)])


def _shuffled(rng, parents, local):
    """``parents`` and ``local`` in a random node order in which some child comes before its parent.

    A forest of lone roots has no such order (the caller gives it an edge first). The reversed order of a
    parents-first listing always qualifies, and ends the search whatever the secret draws.
    """
    parents = np.asarray(parents, dtype=int)
    n = len(parents)
    if np.all(parents < 0):
        raise ValueError("_shuffled: a hierarchy of lone roots has no order with a child before its parent")
    for _ in range(64):
        perm = rng.permutation(n)
        shuffled = _relabel(parents, perm)
        if not _listed_parents_first(shuffled):
            return shuffled, np.asarray(local)[perm]
    perm = np.arange(n)[::-1]
    return _relabel(parents, perm), np.asarray(local)[perm]


def _with_cycle(rng, parents):
    """A copy of ``parents`` in which one non-root node hangs from one of its own descendants (or itself)."""
    parents = np.array(parents, dtype=int)
    inner = np.flatnonzero(parents >= 0)
    node = int(rng.choice(inner if inner.size else np.arange(1, len(parents))))  # all roots: node 0 stays one
    below = [node]
    for i in below:
        below.extend(int(c) for c in np.flatnonzero(parents == i))
    parents[node] = int(rng.choice(below))
    return parents


def _fk_cases(rng, hidden):
    bent = Pose([[0, 0, 0], [1, 0, 0], [1, 0, 0]], [[np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)]] * 3).matrices()
    a = arm(3)
    curl = a.pose("curl").matrices()
    two_frames = np.stack([a.base_pose.matrices(), curl])
    cases = [
        _fk_case([-1], _random_local(rng, 1), "one node: world = local", "a root's world transform is its local one"),
        _fk_case([-1, 0, 1], Pose([[0, 0, 0], [1, 0, 0], [1, 0, 0]], [[1, 0, 0, 0]] * 3).matrices(),
                 "a chain of translations: positions add up"),
        _fk_case([-1, 0, 1], bent, "a chain bent 45 degrees at each joint", "a child's offset must turn with its parent"),
        _fk_case(a.hierarchy.parents, curl, "the 3-link arm in key pose 'curl'"),
        # the same bent chain listed tip first: node 0 is the tip, node 2 the root
        _fk_case([1, 2, -1], bent[::-1], "the bent chain listed tip first, parents [1, 2, -1]",
                 "a child may be listed before its parent: solve a node only once its parent's world matrix is known"),
        _fk_case([2, -1, 1], np.stack([bent[2], bent[0], bent[1]]), "the bent chain listed [tip, root, middle], parents [2, -1, 1]"),
        _fk_case([1, 0, -1], _random_local(rng, 3), "nodes 0 and 1 are each other's parent: a cycle",
                 "a cycle has no world matrices: raise a ValueError that names a node on it"),
        _fk_case(a.hierarchy.parents, two_frames,
                 f"the 3-link arm ({len(a.hierarchy)} nodes), 2 frames at once (base pose, then 'curl'), "
                 f"shape {two_frames.shape}",
                 "local may carry a leading frames axis: solve every frame, and return the shape of local"),
    ]
    for k in range(12 if hidden else 4):
        n = int(rng.integers(2, 12))
        parents = _random_parents(rng, n, forest=k % 2 == 1)
        if k % 4 >= 2 and np.all(parents < 0):  # to be shuffled, it needs a parent and a child
            parents[1] = 0
        roots = int(np.sum(parents < 0))
        what = f"random {n}-node hierarchy" + (f" (a forest: {roots} roots)" if roots > 1 else "")
        hint = "several nodes can be roots (parent -1)" if roots > 1 else None
        local = _random_local(rng, n)
        if k % 4 < 2:
            cases.append(_fk_case(parents, local, what + ", parents first", hint))
        else:
            shuffled, moved = _shuffled(rng, parents, local)
            cases.append(_fk_case(shuffled, moved, what + f", in any order: parents {shuffled.tolist()}", hint))
    for _k in range(4 if hidden else 1):
        n = int(rng.integers(2, 10))
        parents = _random_parents(rng, n, forest=True)
        cycle = _with_cycle(rng, parents)
        cases.append(_fk_case(cycle, _random_local(rng, n), f"random {n}-node forest with a cycle: parents {cycle.tolist()}"))
    for _k in range(4 if hidden else 1):
        n, f = int(rng.integers(2, 10)), int(rng.integers(1, 5))
        parents = _random_parents(rng, n, forest=True)
        cases.append(_fk_case(parents, np.stack([_random_local(rng, n) for _ in range(f)]),
                              f"random {n}-node forest, {f} frames at once, shape ({f}, {n}, 4, 4)"))
    if hidden:
        cases += _skeleton_cases(lambda sk: _fk_case(sk.hierarchy.parents, sk.base_pose.matrices(), f"{sk.name} base pose"))
        h = humanoid()
        crouch = h.pose("crouch").matrices()
        cases.append(_fk_case(*_shuffled(rng, h.hierarchy.parents, crouch), "humanoid crouch, nodes shuffled"))
        cases.append(_fk_case(np.array([0] + [-1] * (len(h) - 1)), crouch,
                              "humanoid-sized forest whose node 0 is its own parent"))
        cases.append(_fk_case(h.hierarchy.parents, np.stack([h.pose(key).matrices() for key in h.key_poses]),
                              f"humanoid, its {len(h.key_poses)} key poses at once"))
    return cases


# --------------------------------------------------------------------------------------------------
# 04.bind_pose_matrices
# --------------------------------------------------------------------------------------------------


def _bind_case(parents, base_local, label, hint=None):
    parents = np.asarray(parents, dtype=int)
    h = _hier(parents)
    expected = np.linalg.inv(forward_kinematics(h, base_local))
    M = np.asarray(base_local)[:, :3, :3]
    rigid = np.allclose(M @ np.swapaxes(M, -1, -2), np.eye(3), atol=1e-9)
    return Case(args=(parents, base_local), expected=expected, label=label, hint=hint, group=_RIGID if rigid else _SCALED)


def _bind_cases(rng, hidden):
    cases = [
        _bind_case([-1], np.eye(4)[None], "one node at the origin: B = I"),
        _bind_case([-1, 0], Pose([[2, 0, 0], [1, 0, 0]], [[1, 0, 0, 0]] * 2).matrices(),
                   "two translated nodes: B undoes the world translation",
                   "B undoes the base pose's world transform, not the local one"),
    ]
    a = arm(3, base_angles=np.radians([20, 50, -30]))
    cases.append(_bind_case(a.hierarchy.parents, a.base_pose.matrices(), "the bent 3-link arm's base pose"))
    for k in range(6 if hidden else 3):  # visible k = 2 is a forest, as some hidden ones are
        n = int(rng.integers(2, 10))
        scale = k % 2 == 1
        parents = _random_parents(rng, n, forest=k % 4 >= 2)
        cases.append(_bind_case(parents, _random_local(rng, n, scale=scale),
                                f"random {n}-node base pose" + (" with scale" if scale else "")
                                + (f" (a forest: {int(np.sum(parents < 0))} roots)" if np.sum(parents < 0) > 1 else ""),
                                "scaled matrices are not rigid: the transpose trick is not their inverse"
                                if scale else None))
    if hidden:
        cases += _skeleton_cases(lambda sk: _bind_case(sk.hierarchy.parents, sk.base_pose.matrices(), f"{sk.name} base pose"))
    return cases


# --------------------------------------------------------------------------------------------------
# 04.skinning_matrices
# --------------------------------------------------------------------------------------------------


def _between_case(K_a, K_b, label, hint=None):
    return Case(args=(K_a, K_b), expected=skinning_matrices_between(K_a, K_b), label=label, hint=hint,
                group=_ONE_FRAME if np.ndim(K_a) == np.ndim(K_b) == 3 else _FRAMES)


def _between_cases(rng, hidden):
    h = humanoid()
    K = {key: forward_kinematics(h.hierarchy, h.pose(key)) for key in h.key_poses}
    K_base = forward_kinematics(h.hierarchy, h.base_pose)
    keys = list(K)
    cases = [
        _between_case(K["wave"], K["wave"], "humanoid from 'wave' to 'wave': nothing moves, every matrix is I"),
        _between_case(K_base, K["wave"], "humanoid from its base pose to 'wave': this is S of 'wave'",
                      "from the base pose the answer is the skinning matrix of pose b itself (lesson, section 3)"),
        _between_case(K["wave"], K_base, "humanoid from 'wave' back to its base pose",
                      "going back must undo pose a exactly: the result times S of 'wave' is the identity"),
    ]
    for k in range(5 if hidden else 2):
        n = int(rng.integers(1, 8))
        scale = k % 2 == 1
        cases.append(_between_case(_random_local(rng, n, scale), _random_local(rng, n, scale),
                                   f"random poses a and b of {n} joints" + (" with scale" if scale else ""),
                                   "scaled matrices are not rigid: the transpose is not their inverse" if scale else None))
    frames = np.stack([K[key] for key in keys])
    cases.append(_between_case(K["crouch"], frames, f"humanoid from 'crouch' to each of its {len(keys)} key poses, "
                               f"K_b of shape ({len(keys)}, n, 4, 4)",
                               "K_a or K_b may have a leading frames axis: one result per frame"))
    n, f = int(rng.integers(1, 8)), int(rng.integers(2, 5))
    cases.append(_between_case(np.stack([_random_local(rng, n) for _ in range(f)]),
                               np.stack([_random_local(rng, n) for _ in range(f)]),
                               f"random poses a and b, {f} frames of {n} joints each, frame by frame"))
    if hidden:
        for _k in range(4):
            n, f = int(rng.integers(1, 8)), int(rng.integers(1, 6))
            K_a = _random_local(rng, n)
            K_b = np.stack([_random_local(rng, n) for _ in range(f)])
            cases.append(_between_case(*((K_a, K_b) if _k % 2 else (K_b, K_a)),
                                       f"random {'K_b' if _k % 2 else 'K_a'} of {f} frames, the other of one, {n} joints"))
    return cases


# --------------------------------------------------------------------------------------------------
# 04.skinning_from_delta
# --------------------------------------------------------------------------------------------------


def _delta_case(parents, base_local, delta_local, label, hint=None):
    parents = np.asarray(parents, dtype=int)
    return Case(args=(parents, base_local, delta_local), expected=skinning_from_delta(parents, base_local, delta_local),
                label=label, hint=hint, group=_roots_group(parents))


def _from_delta_cases(rng, hidden):
    a = arm(3, base_angles=np.radians([20, 50, -30]))
    par = a.hierarchy.parents
    base = a.base_pose.matrices()
    n = len(a)
    cases = [
        _delta_case(par, base, np.tile(np.eye(4), (n, 1, 1)), "identity delta: S = I for every joint",
                    "with the identity delta the current pose is the base pose, so K = B^-1 and S = I"),
        _delta_case(par, base, a.key_poses["bend"].matrices(), "bent arm, key pose 'bend'",
                    "the delta is concatenated onto the base pose, a product of transforms, in the base frame (lesson, sections 3 and 4)"),
    ]
    for k in range(6 if hidden else 2):
        m = int(rng.integers(2, 9))
        cases.append(_delta_case(_random_parents(rng, m, forest=k % 2 == 1), _random_local(rng, m, scale=False),
                                 _random_local(rng, m, scale=False), f"random {m}-node base pose and delta"
                                 + (" (a forest)" if k % 2 == 1 else "")))
    if hidden:
        h = humanoid()
        for key, d in h.key_poses.items():
            cases.append(_delta_case(h.hierarchy.parents, h.base_pose.matrices(), d.matrices(), f"humanoid {key!r}"))
    return cases


_FK_REFS = (
    "coursekit.hierarchy.forward_kinematics",
    "coursekit.forward_kinematics",
    "coursekit.hierarchy.HierarchyState",
    "coursekit.HierarchyState",
)
_BIND_REFS = (
    "coursekit.hierarchy.bind_pose_matrices",
    "coursekit.bind_pose_matrices",
    "coursekit.hierarchy.HierarchyPoseSet",
    "coursekit.HierarchyPoseSet",
)
_SKIN_REFS = ("coursekit.hierarchy.skinning_matrices", "coursekit.skinning_matrices")

TASKS = [
    Task(
        id="04.forward_kinematics",
        function="forward_kinematics",
        points=2,
        title="forward kinematics",
        visible=partial(_fk_cases, hidden=False),
        hidden=partial(_fk_cases, hidden=True),
        groups=((_ORDERED, 0.5), (_ANY_ORDER, 1), (_FK_FRAMES, 0.5)),
        references=("coursekit.grading.tasks.ch04.forward_kinematics_any_order",
                    "coursekit.grading.tasks.ch04.parents_first_order") + _FK_REFS,
        hint="a node's world matrix needs its parent's first, wherever the parent is listed; a node whose parents never "
             "reach a root is on a cycle; a frames axis leads (lesson, section 1)",
    ),
    Task(
        id="04.bind_pose_matrices",
        function="bind_pose_matrices",
        points=2,
        title="bind pose matrices B",
        visible=partial(_bind_cases, hidden=False),
        hidden=partial(_bind_cases, hidden=True),
        groups=((_RIGID, 1), (_SCALED, 1)),
        references=_BIND_REFS + _FK_REFS,
        hint="B comes from the base pose's WORLD matrices, and scaled ones are not rigid (lesson, section 2)",
        atol=1e-7,
    ),
    Task(
        id="04.skinning_matrices",
        function="skinning_matrices_between",
        points=1,
        title="skinning matrices from pose a to pose b",
        visible=partial(_between_cases, hidden=False),
        hidden=partial(_between_cases, hidden=True),
        groups=((_ONE_FRAME, 0.5), (_FRAMES, 0.5)),
        references=("coursekit.grading.tasks.ch04.skinning_matrices_between",) + _SKIN_REFS,
        hint="from a pose to itself every matrix is the identity, and from the base pose it is that pose's S; a mesh "
             "carried from a to b and back must not move (lesson, section 3)",
        atol=1e-7,
    ),
    Task(
        id="04.skinning_from_delta",
        function="skinning_from_delta",
        points=2,
        title="the update loop: delta to S",
        visible=partial(_from_delta_cases, hidden=False),
        hidden=partial(_from_delta_cases, hidden=True),
        groups=((_TREE, 1), (_FOREST, 1)),
        references=("coursekit.grading.tasks.ch04.skinning_from_delta",) + _FK_REFS + _BIND_REFS + _SKIN_REFS,
        hint="the delta acts in each node's base frame; the bind pose matrices come from the base pose alone (lesson, sections 3 and 4)",
        atol=1e-7,
    ),
]


# --------------------------------------------------------------------------- debug, predict, self-check
# (issue 14). The answers are computed here with coursekit's reference, never typed in.

_DEBUG_SYMPTOM = ("at the base pose every vertex stays where it is, but as soon as the character moves the vertices fly "
                  "off instead of following their joints (lesson, section 3)")


def _skinned(vertices, joints, K, B):
    """Each vertex (m, 3) moved rigidly by the skinning matrix K B of its joint."""
    homogeneous = np.concatenate([vertices, np.ones((len(vertices), 1))], axis=1)
    return np.einsum("mij,mj->mi", (K @ B)[joints], homogeneous)[:, :3]


def _skin_vertices_case(rng, key, label):
    h = humanoid()
    K = forward_kinematics(h.hierarchy, h.base_pose if key is None else h.pose(key))
    B = np.linalg.inv(forward_kinematics(h.hierarchy, h.base_pose))
    m = int(rng.integers(3, 12))
    joints = rng.integers(0, len(h), m)
    vertices = np.linalg.inv(B)[joints, :3, 3] + rng.normal(scale=0.05, size=(m, 3))  # near their joints at the base pose
    return Case((vertices, joints, K, B), {}, _skinned(vertices, joints, K, B), f"{label}, {m} vertices")


def _random_skin_case(rng, label):
    n, m = int(rng.integers(2, 8)), int(rng.integers(1, 10))
    parents = _random_parents(rng, n)
    B = np.linalg.inv(forward_kinematics(_hier(parents), _random_local(rng, n)))
    K = forward_kinematics(_hier(parents), _random_local(rng, n))
    joints = rng.integers(0, n, m)
    vertices = rng.normal(size=(m, 3))
    return Case((vertices, joints, K, B), {}, _skinned(vertices, joints, K, B), f"{label} of {n} joints, {m} vertices")


def _skin_v_visible(rng):
    return [_skin_vertices_case(rng, None, "humanoid at its base pose"), _skin_vertices_case(rng, "wave", "humanoid waving"),
            _random_skin_case(rng, "a random skeleton")]


def _skin_v_hidden(rng):
    h = humanoid()
    return ([_skin_vertices_case(rng, key, f"humanoid {key!r}") for key in h.key_poses]
            + [_random_skin_case(rng, "a random skeleton") for _ in range(8)])


def _two_joint_arm(angle):
    h = _hier([-1, 0])
    base = Pose([[0, 0, 0], [1, 0, 0]], [[1, 0, 0, 0]] * 2).matrices()
    current = Pose([[0, 0, 0], [1, 0, 0]], [[np.cos(angle / 2), 0, 0, np.sin(angle / 2)], [1, 0, 0, 0]]).matrices()
    return forward_kinematics(h, current), np.linalg.inv(forward_kinematics(h, base))


def _predict_vertex():
    K, B = _two_joint_arm(np.pi / 2)
    return np.round((K[1] @ B[1] @ np.array([2.0, 0.0, 0.0, 1.0]))[:3], 12)


def _base_pose_choice():
    K, B = _two_joint_arm(0.0)
    S_identity = np.allclose(K @ B, np.eye(4))
    K_identity = np.allclose(K, np.eye(4))
    return {(True, False): "b", (True, True): "a"}.get((S_identity, K_identity), "c")


def _answer_tasks():
    return [
        question("04.predict_vertex", "Predict: where a skinned vertex goes when the root turns", Vector((3,)), _predict_vertex(),
                 points=1, difficulty=2, minutes=6, label="the vertex's current world position",
                 explanation="B of the child takes the vertex into its base frame: (2, 0, 0) - (1, 0, 0) = (1, 0, 0). The child "
                             "now sits at (0, 1, 0), turned 90 degrees with its parent, so K carries (1, 0, 0) to (0, 1, 0) + "
                             "(0, 1, 0) = (0, 2, 0). Lesson, section 3."),
        question("04.self_inverse", "Check yourself 1: why B is an inverse",
                 Choice({"a": "inverting makes the matrix rigid",
                         "b": "skinning needs the motion from the base pose to the current pose; the base pose must be undone "
                              "first, and undoing a transform is its inverse",
                         "c": "the file stores the inverse, so it is cheaper"}), "b", difficulty=2,
                 explanation="Skinning needs the motion from the base pose to the current pose, world-T-n at t times n-T-world "
                             "at the base, and n-T-world = (world-T-n)^-1: the frame rule reads a transform backwards as its "
                             "inverse."),
        question("04.self_order", "Check yourself 2: which matrix of S = K B acts first",
                 Choice({"a": "K: it moves the vertex to the current pose, then B fixes the base",
                         "b": "B, on the right: it takes the vertex into the joint's base-pose frame; then K carries it to the "
                              "current world pose",
                         "c": "they commute, so neither"}), "b", minutes=2,
                 explanation="B, on the right: it undoes the base pose, taking the vertex into joint n's base-pose frame. Then K "
                             "carries it to the current world pose."),
        question("04.self_fixed", "Check yourself 3: what changes when the character moves",
                 Choice({"a": "K and S change every update; B is fixed, computed once on load from the base pose",
                         "b": "all three change every update", "c": "only S changes"}), "a", minutes=2,
                 explanation="K and S change every update; B is fixed, computed once on load from the constant base pose."),
        question("04.self_base_pose", "Check yourself 4: S and K at the base pose",
                 Choice({"a": "every S and every K is the identity",
                         "b": "every S is the identity; the K are the base pose's world matrices, B^-1, not the identity in "
                              "general",
                         "c": "S and K are both B^-1"}), _base_pose_choice(), difficulty=2,
                 explanation="Every S = I. The K are the base pose's world matrices, B^-1: not the identity in general."),
        question("04.self_hand", "Check yourself 5: the hand's S in wave",
                 Choice({"a": "a rounding error", "b": "the bind pose matrices change with the pose",
                         "c": "forward kinematics: the hand's world matrix is its parents' matrices times its own, so it moves "
                              "when the shoulder or the elbow turns"}), "c", minutes=2,
                 explanation="Forward kinematics: the hand's world matrix is its parents' matrices times its own local one, so "
                             "it moves when the shoulder or the elbow turns."),
    ]


TASKS += [
    Task(
        id="04.skin_vertices",
        function="skin_vertices",
        kind="debug",
        title="Debug: vertices that follow one joint each",
        points=1,
        difficulty=2,
        minutes=8,
        visible=_skin_v_visible,
        hidden=_skin_v_hidden,
        references=_SKIN_REFS + _BIND_REFS + _FK_REFS,
        hint=_DEBUG_SYMPTOM,
    ),
    *_answer_tasks(),
]

for _task, (_difficulty, _minutes) in zip(TASKS[:4], [(3, 18), (2, 10), (1, 8), (3, 12)]):
    _task.difficulty, _task.minutes = _difficulty, _minutes
