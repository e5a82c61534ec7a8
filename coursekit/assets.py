"""The course's own skinned asset type, which the glTF and MD5 readers produce and the writer takes.

A :class:`SkinnedAsset` holds one hierarchy of nodes (joints and the other nodes of a scene), its base
pose (the local rest transforms), skins (which nodes are joints, and their inverse bind matrices),
mesh primitives bound to a skin, and animation clips of per-node tracks.

Conventions
-----------
- ``Primitive.joints`` index into the primitive's skin's ``joints`` list (as in glTF), not into the
  hierarchy; ``Skin.joints`` index into the hierarchy.
- A skin's matrices are :math:`S_j = K_{joints[j]}\\, B_j`, with :math:`B_j` the inverse bind matrix.
- Skinned positions are in world space: the transform of the node that carries the mesh is ignored
  (the glTF 2.0 rule).
- Track values: translation and scale ``(k, 3)``, rotation ``(k, 4)`` quaternions ``(w, x, y, z)``;
  for ``CUBICSPLINE`` they are ``(k, 3, c)``: in-tangent, value, out-tangent per key.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import AnimationError, AssetError, SkinError
from .hierarchy import Hierarchy, Pose, forward_kinematics
from .transforms import quat_slerp

__all__ = ["Track", "Clip", "Skin", "Primitive", "SkinnedAsset", "SKINNING_METHODS"]

#: The ``method`` values of :meth:`SkinnedAsset.skinned_positions`.
SKINNING_METHODS = ("lbs", "rigid", "dqs")

_PATHS = {"translation": 3, "rotation": 4, "scale": 3}


def _key_interval(times: np.ndarray, t: float) -> tuple[int, float]:
    """Index i of the key interval [t_i, t_{i+1}] holding t (clamped to the first and last), and u in [0, 1]."""
    k = len(times)
    if k == 1 or t <= times[0]:
        return 0, 0.0
    if t >= times[-1]:
        return k - 2, 1.0
    i = int(np.searchsorted(times, t, side="right")) - 1
    i = min(max(i, 0), k - 2)
    dt = times[i + 1] - times[i]
    return i, float((t - times[i]) / dt) if dt > 0 else 0.0


def _slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """Slerp of two quaternions on the shorter arc (one key pair; the batched one is transforms.quat_slerp)."""
    na, nb = np.sqrt(a @ a), np.sqrt(b @ b)
    if not (na > 1e-12 and nb > 1e-12):
        return quat_slerp(a, b, u)  # raises the proper QuaternionError
    a, b = a / na, b / nb
    d = float(a @ b)
    if d < 0.0:
        b, d = -b, -d
    d = min(d, 1.0)
    omega = np.arccos(d)
    so = np.sin(omega)
    if so < 1e-9:
        q = (1.0 - u) * a + u * b
    else:
        q = (np.sin((1.0 - u) * omega) / so) * a + (np.sin(u * omega) / so) * b
    return q / np.sqrt(q @ q)


def _hermite(v0, b0, v1, a1, u: float, dt: float):
    r"""glTF CUBICSPLINE: :math:`p(u) = (2u^3-3u^2+1)v_0 + (u^3-2u^2+u)\,\Delta t\,b_0 + (-2u^3+3u^2)v_1 + (u^3-u^2)\,\Delta t\,a_1`."""
    u2, u3 = u * u, u * u * u
    return (
        (2 * u3 - 3 * u2 + 1) * v0
        + (u3 - 2 * u2 + u) * dt * b0
        + (-2 * u3 + 3 * u2) * v1
        + (u3 - u2) * dt * a1
    )


@dataclass
class Track:
    """The keys of one channel of one node.

    Attributes
    ----------
    node : int
        Index of the animated node in the asset's hierarchy.
    path : {"translation", "rotation", "scale"}
    times : (k,) float
        Key times in seconds, increasing.
    values : (k, c) or (k, 3, c) float
        c = 3 for translation and scale, 4 for rotation (w, x, y, z); ``(k, 3, c)`` for CUBICSPLINE.
    interpolation : {"LINEAR", "STEP", "CUBICSPLINE"}
    """

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str = "LINEAR"

    def check(self) -> None:
        """Raise :class:`AnimationError` (naming the node and the channel) if the keys are unusable.

        A track that passed is remembered (until its ``times`` or ``values`` are replaced), so that
        sampling every frame does not repeat the checks.
        """
        stamp = (id(self.times), id(self.values), self.path, self.interpolation)
        if getattr(self, "_checked", None) == stamp:
            return
        where = f"track of node {self.node}, {self.path!r}"
        if self.path not in _PATHS:
            raise AnimationError(f"{where}: unknown path; use 'translation', 'rotation' or 'scale'")
        if self.interpolation not in ("LINEAR", "STEP", "CUBICSPLINE"):
            raise AnimationError(f"{where}: unknown interpolation {self.interpolation!r}; use LINEAR, STEP or CUBICSPLINE")
        t = np.asarray(self.times, dtype=np.float64)
        v = np.asarray(self.values, dtype=np.float64)
        c = _PATHS[self.path]
        want = (len(t), 3, c) if self.interpolation == "CUBICSPLINE" else (len(t), c)
        if t.ndim != 1 or len(t) == 0:
            raise AnimationError(f"{where}: times must be a non-empty 1-D array, got shape {t.shape}")
        if v.shape != want:
            raise AnimationError(f"{where}: values have shape {v.shape}, expected {want} for {self.interpolation}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise AnimationError(f"{where}: times or values contain NaN or infinity")
        if np.any(np.diff(t) < 0):
            i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
            raise AnimationError(f"{where}: key {i} at {t[i]} s comes before key {i - 1} at {t[i - 1]} s; sort the keys")
        object.__setattr__(self, "_checked", stamp)

    def sample(self, time: float) -> np.ndarray:
        r"""The channel's value at ``time`` seconds (clamped to the first and last key).

        - ``STEP``: the value of the last key at or before ``time``;
        - ``LINEAR``: :math:`(1-u) v_i + u v_{i+1}`, and for rotations
          :math:`\operatorname{slerp}(q_i, q_{i+1}, u)` on the shorter arc;
        - ``CUBICSPLINE``: the glTF cubic Hermite spline, whose tangents are scaled by the key interval
          :math:`\Delta t = t_{i+1} - t_i` (see :func:`_hermite`); a rotation is normalized afterwards.

        Returns
        -------
        value : (3,) or (4,) float
        """
        t = np.asarray(self.times, dtype=np.float64)
        v = np.asarray(self.values, dtype=np.float64)
        rot = self.path == "rotation"
        if self.interpolation == "STEP":
            i = max(int(np.searchsorted(t, time, side="right")) - 1, 0)
            out = v[i].copy()
        elif self.interpolation == "CUBICSPLINE":
            i, u = _key_interval(t, time)
            if len(t) == 1:
                out = v[0, 1].copy()
            else:
                dt = float(t[i + 1] - t[i])
                out = _hermite(v[i, 1], v[i, 2], v[i + 1, 1], v[i + 1, 0], u, dt)
        else:
            i, u = _key_interval(t, time)
            if len(t) == 1 or u == 0.0:
                out = v[i].copy()
            elif u == 1.0:
                out = v[i + 1].copy()
            elif rot:
                out = _slerp(v[i], v[i + 1], u)
            else:
                out = (1.0 - u) * v[i] + u * v[i + 1]
        if rot:
            n = np.linalg.norm(out)
            if not n > 1e-12:
                raise AnimationError(f"track of node {self.node}: rotation at {time} s is a zero quaternion")
            out = out / n
        return out


@dataclass
class Clip:
    """An animation clip: tracks over a common time line.

    Attributes
    ----------
    name : str
    tracks : list of Track
    duration : float
        Seconds; the largest key time of any track.
    """

    name: str
    tracks: list[Track]
    duration: float

    def local_time(self, time: float, loop: bool = True) -> float:
        """Map a time in seconds onto the clip: wrapped into [0, duration] when looping, else clamped."""
        try:
            t = float(time)
        except (TypeError, ValueError):
            raise AnimationError(f"clip {self.name!r}: time {time!r} is not a number of seconds") from None
        if not np.isfinite(t):
            raise AnimationError(f"clip {self.name!r}: time {time!r} is not finite")
        d = float(self.duration)
        if d <= 0:
            return 0.0
        if loop:
            # the last key stays reachable: exactly `duration` is the end of the loop, not its start
            return t if 0.0 <= t <= d else t % d
        return min(max(t, 0.0), d)

    def sample(self, time: float, base_pose: Pose, loop: bool = True) -> Pose:
        r"""The local pose at ``time``: the base pose with every animated channel replaced by its track's value.

        glTF and MD5 tracks hold absolute local values (not deltas), so an animated channel replaces the
        base pose's; channels without a track keep their base values.

        Parameters
        ----------
        time : float
            Seconds. With ``loop`` a time past the end wraps around (``time % duration``), otherwise it
            clamps; a track whose first key is after 0 holds its first value until then.
        base_pose : Pose
            Local rest transforms of every node.
        loop : bool

        Returns
        -------
        pose : Pose
            A new pose.

        Raises
        ------
        AnimationError
            A non-finite time, or a track that is malformed or names a node the pose lacks.
        """
        if not isinstance(base_pose, Pose):
            raise AnimationError(f"clip {self.name!r}: base_pose must be a Pose, got {type(base_pose).__name__}")
        t = self.local_time(time, loop)
        trs = {"translation": base_pose.translation.copy(), "rotation": base_pose.rotation.copy(), "scale": base_pose.scale.copy()}
        n = len(base_pose)
        for track in self.tracks:
            if track.path == "weights":  # morph target weights do not move the skeleton
                continue
            if not 0 <= int(track.node) < n:
                raise AnimationError(
                    f"clip {self.name!r}: a {track.path} track animates node {track.node}, but the pose has {n} nodes"
                )
            track.check()
            trs[track.path][int(track.node)] = track.sample(t)
        return Pose(trs["translation"], trs["rotation"], trs["scale"])


@dataclass
class Skin:
    """Which hierarchy nodes act as joints, and their inverse bind matrices B.

    Attributes
    ----------
    name : str
    joints : (j,) int
        Hierarchy node index of each joint.
    inverse_bind_matrices : (j, 4, 4) float
        Identity where a file gives none.
    """

    name: str
    joints: np.ndarray
    inverse_bind_matrices: np.ndarray


@dataclass
class Primitive:
    """One skinned triangle mesh.

    Attributes
    ----------
    name : str
    node : int
        Hierarchy index of the node that carries the mesh (its own transform is ignored for skinning).
    skin : int
        Index into ``SkinnedAsset.skins``.
    positions : (v, 3) float
        Bind-space positions.
    faces : (f, 3) int
    joints : (v, k) int
        Indices into the skin's ``joints``.
    weights : (v, k) float
        Rows sum to 1.
    normals : (v, 3) float or None
    uvs : (v, 2) float or None
    """

    name: str
    node: int
    skin: int
    positions: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None


@dataclass
class SkinnedAsset:
    """A skinned character: hierarchy, base pose, skins, primitives and animations.

    Attributes
    ----------
    name : str
    hierarchy : Hierarchy
    base_pose : Pose
        Local rest transforms of every node.
    skins : list of Skin
    primitives : list of Primitive
        Ordered by the index of the node that carries the mesh, then by primitive index.
    animations : list of Clip
    attribution : str
        Credit text for third-party assets ("" for coursekit's own).
    source : str
        Where it was read from ("" for procedural assets).
    """

    name: str
    hierarchy: Hierarchy
    base_pose: Pose
    skins: list[Skin]
    primitives: list[Primitive]
    animations: list[Clip] = field(default_factory=list)
    attribution: str = ""
    source: str = ""

    # ----------------------------------------------------------------------------------------------
    # the per-frame pipeline of chapters 03 to 06
    # ----------------------------------------------------------------------------------------------

    def animation(self, which: int | str) -> Clip:
        """The clip with index or name ``which``.

        Raises
        ------
        AnimationError
            If there is no such clip, listing the ones there are.
        """
        names = [c.name for c in self.animations]
        if isinstance(which, Clip):
            return which
        if isinstance(which, (int, np.integer)) and not isinstance(which, bool):
            if not -len(names) <= which < len(names):
                raise AnimationError(
                    f"{self.name!r} has {len(names)} animation(s), no index {which}"
                    + (f"; use 0..{len(names) - 1} or a name: {', '.join(map(repr, names))}" if names else
                       "; pass animation=None for the base pose")
                )
            return self.animations[int(which)]
        if isinstance(which, str):
            if which in names:
                return self.animations[names.index(which)]
            raise AnimationError(
                f"{self.name!r} has no animation named {which!r}; known: {', '.join(map(repr, names)) or 'none'}"
            )
        raise AnimationError(f"animation: expected an index or a name, got {type(which).__name__}")

    def pose(self, animation: int | str | None = 0, time: float = 0.0, loop: bool = True) -> Pose:
        """The local pose of every node at ``time`` seconds of ``animation``.

        ``animation=None`` gives the base pose; so does the default 0 when the asset has no animations.
        """
        if animation is None or (not self.animations and isinstance(animation, int) and animation == 0):
            return self.base_pose.copy()
        return self.animation(animation).sample(time, self.base_pose, loop)

    def local_transforms(self, animation: int | str | None = 0, time: float = 0.0, loop: bool = True) -> np.ndarray:
        """Local matrices :math:`T R S` of the pose at ``time``, ``(n, 4, 4)``."""
        return self.pose(animation, time, loop).matrices()

    def world_transforms(self, animation: int | str | None = 0, time: float = 0.0, loop: bool = True) -> np.ndarray:
        r"""K, the world transforms of every node at ``time``: forward kinematics of the sampled pose, ``(n, 4, 4)``."""
        return forward_kinematics(self.hierarchy, self.local_transforms(animation, time, loop))

    def skinning_matrices(self, animation: int | str | None = 0, time: float = 0.0, loop: bool = True) -> list[np.ndarray]:
        r"""Per skin, :math:`S_j = K_{joints[j]}\, B_j`, ``(j, 4, 4)`` with B the inverse bind matrices."""
        K = self.world_transforms(animation, time, loop)
        return self.skinning_matrices_from(K)

    def skinning_matrices_from(self, K: np.ndarray) -> list[np.ndarray]:
        """Per skin, S = K[joints] B, from world transforms K ``(n, 4, 4)`` that you computed yourself."""
        out = []
        for si, skin in enumerate(self.skins):
            J = np.asarray(skin.joints, dtype=np.int64)
            B = np.asarray(skin.inverse_bind_matrices, dtype=np.float64)
            if J.ndim != 1 or B.shape != (len(J), 4, 4):
                raise AssetError(
                    f"skin {si} ({skin.name!r}): {J.shape} joints but inverse bind matrices of shape {B.shape}; "
                    "give one (4, 4) matrix per joint"
                )
            if J.size and (J.min() < 0 or J.max() >= len(K)):
                raise AssetError(f"skin {si} ({skin.name!r}): a joint index is outside the {len(K)} nodes")
            out.append(K[J] @ B)
        return out

    def _primitive_skin(self, p: int, S: list[np.ndarray]) -> np.ndarray:
        prim = self.primitives[p]
        if not 0 <= prim.skin < len(S):
            raise AssetError(f"primitive {p} ({prim.name!r}) uses skin {prim.skin}, but there are {len(S)} skins")
        return S[prim.skin]

    def skinned_positions(
        self, animation: int | str | None = 0, time: float = 0.0, method: str = "lbs", loop: bool = True
    ) -> list[np.ndarray]:
        r"""World-space positions of every primitive at ``time`` of ``animation``.

        The pipeline of chapters 03 to 06: sample the pose, local matrices, forward kinematics (K),
        :math:`S = K B`, then skin each primitive:

        - ``"lbs"``: :math:`v' = \sum_i w_i S_{n_i} v` (weights rescaled to sum to 1, as engines do for
          quantized file weights);
        - ``"rigid"``: each vertex follows only its strongest influence, :math:`v' = S_n v`;
        - ``"dqs"``: dual quaternion skinning (chapter 09, :func:`coursekit.skinning.dqs`).

        Returns
        -------
        positions : list of (v, 3) float
            One per primitive, in the order of :attr:`primitives`.
        """
        from . import skinning as sk  # layer 6, imported late to keep the layers apart

        fn = _method(method, sk)
        S = self.skinning_matrices(animation, time, loop)
        out = []
        for p, prim in enumerate(self.primitives):
            skin = self._primitive_skin(p, S)
            out.append(fn(prim, skin))
        return out

    def skinned_normals(
        self, animation: int | str | None = 0, time: float = 0.0, method: str = "lbs", loop: bool = True
    ) -> list[np.ndarray]:
        r"""World-space unit normals of every primitive, skinned with the inverse transpose of the blended matrix.

        A primitive without stored normals gets the area-weighted normals of its skinned surface.
        """
        from . import skinning as sk

        _method(method, sk)
        S = self.skinning_matrices(animation, time, loop)
        out = []
        for p, prim in enumerate(self.primitives):
            skin = self._primitive_skin(p, S)
            if prim.normals is None:
                pos = _method(method, sk)(prim, skin)
                out.append(sk.vertex_normals(pos, prim.faces))
            elif method == "rigid":
                J = _strongest(prim)
                out.append(sk.rigid_normals(prim.normals, J, skin))
            elif method == "dqs":
                f = getattr(sk, "dqs_normals", None)
                if f is None:
                    raise SkinError("method='dqs': coursekit.skinning.dqs_normals is not available in this version")
                out.append(f(prim.normals, prim.joints, prim.weights, skin))
            else:
                out.append(sk.lbs_normals(prim.normals, prim.joints, prim.weights, skin, normalize=True))
        return out

    def rest_positions(self) -> list[np.ndarray]:
        """Bind-space positions of every primitive (copies), in the order of :attr:`primitives`."""
        return [np.array(p.positions, dtype=np.float64) for p in self.primitives]

    @property
    def vertex_count(self) -> int:
        """Vertices of all primitives together."""
        return int(sum(len(p.positions) for p in self.primitives))

    def __repr__(self) -> str:
        anims = ", ".join(f"{c.name!r} {c.duration:.2f} s" for c in self.animations) or "none"
        return (
            f"SkinnedAsset({self.name!r}: {len(self.hierarchy)} nodes, {len(self.skins)} skin(s), "
            f"{len(self.primitives)} primitive(s), {self.vertex_count} vertices, animations: {anims})"
        )


def _strongest(prim: Primitive) -> np.ndarray:
    """Each vertex's strongest influence, the rigid bind nearest to a weighted one."""
    J = np.asarray(prim.joints)
    W = np.asarray(prim.weights)
    if J.ndim == 1:
        return J
    return np.take_along_axis(J, np.argmax(W, axis=1)[:, None], axis=1)[:, 0]


def _method(method: str, sk):
    """The function ``f(primitive, skin) -> (v, 3)`` for a skinning method name."""
    if method == "lbs":
        return lambda prim, S: sk.lbs(prim.positions, prim.joints, prim.weights, S, normalize=True)
    if method == "rigid":
        return lambda prim, S: sk.rigid(prim.positions, _strongest(prim), S)
    if method == "dqs":
        f = getattr(sk, "dqs", None)
        if f is None:
            raise SkinError("method='dqs': coursekit.skinning.dqs is not available in this version; use 'lbs' or 'rigid'")
        return lambda prim, S: f(prim.positions, prim.joints, sk.normalize_weights(prim.weights), S)
    raise SkinError(f"unknown skinning method {method!r}; use one of {', '.join(map(repr, SKINNING_METHODS))}")
