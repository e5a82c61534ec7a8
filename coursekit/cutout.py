r"""Cut-out (skeletal + sprite) animation: sprite parts on planes parented to the joints of a hierarchy.

This is the slides' recipe for the Dragon Quest style:

1. a hierarchy of joints that translate, rotate **and** scale (a scaled joint squashes or stretches
   the planes under it, a translated one lets a part slide or bob, which rotation alone cannot do);
2. pieces of the character drawn on planes as sprite sheet sequences, each with its own keyframe
   controller choosing the cell;
3. each plane's transform is relative to its joint, so the plane's world matrix is

   .. math:: W_{part} = K_{joint}\,P_{part},\qquad K_{joint} = {}^{world}T_{joint} \text{ (forward kinematics)}

and a skeleton controller cycles a few key poses, here interpolated with Catmull-Rom on a loop (4
influences per segment), not necessarily lerp. A rig with p animated parts runs p + 1 keyframe
controllers: one per animated part and one for the skeleton.

2D poses are 5 channels per joint, ``(tx, ty, angle, sx, sy)``: translation in rig units, the angle
in radians counter-clockwise about z, and the scale along the joint's own x and y. They become 4x4
matrices :math:`T R S` in the z = 0 plane, so the course's 3D forward kinematics applies unchanged.

Godot's cut-out scenes are read by :func:`coursekit.io.read_godot_scene` (the I/O layer).

Where this sits among coursekit's layers, and the conventions it keeps: ARCHITECTURE.md in the repository.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .animation import KeyframeController, sample_keys
from .errors import CutoutError
from .hierarchy import Hierarchy, forward_kinematics
from .sprites import SpriteSheet
from .transforms import quat_from_axis_angle, trs_to_matrix

__all__ = [
    "CHANNELS",
    "pose2d_matrices",
    "SpritePart",
    "CutoutRig",
    "world_matrices_without_inherited_scale",
]

CHANNELS = ("tx", "ty", "angle", "sx", "sy")


def _channels(x, n: int | None, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim < 1 or a.shape[-1] != 5 or (n is not None and (a.ndim < 2 or a.shape[-2] != n)):
        want = f"(..., {n}, 5)" if n is not None else "(..., 5)"
        raise CutoutError(f"{name}: expected shape {want} channels (tx, ty, angle, sx, sy), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise CutoutError(f"{name}: contains NaN or infinity")
    return a


def pose2d_matrices(channels) -> np.ndarray:
    r"""4x4 matrices :math:`T(t_x, t_y)\,R_z(\theta)\,S(s_x, s_y)` from 2D pose channels.

    Parameters
    ----------
    channels : (..., 5) float
        ``(tx, ty, angle, sx, sy)``, angle in radians counter-clockwise.

    Returns
    -------
    M : (..., 4, 4) float
        Acting in the z = 0 plane (z is left alone).
    """
    c = _channels(channels, None, "channels")
    zero = np.zeros_like(c[..., 2])
    q = quat_from_axis_angle(np.broadcast_to([0.0, 0.0, 1.0], c.shape[:-1] + (3,)), c[..., 2])
    t = np.stack([c[..., 0], c[..., 1], zero], axis=-1)
    s = np.stack([c[..., 3], c[..., 4], zero + 1.0], axis=-1)
    return trs_to_matrix(t, q, s)


@dataclass
class SpritePart:
    """A piece of the character: a plane showing a sprite sequence, fixed relative to one joint.

    Parameters
    ----------
    name : str
    joint : int or str
        The joint it hangs on (index or name in the rig's hierarchy).
    image : (H, W[, C]) array
        The part's sprite sheet image.
    sheet : SpriteSheet
        The sheet's layout.
    frames : sequence of int
        Cell indices of the part's sequence (one cell: a still part, no controller needed).
    durations : sequence of float, optional
        Seconds per frame; defaults to 0.125 s each.
    mode : {"loop", "pingpong", "clamp"}
        The part's own controller mode.
    size : (2,) float
        Plane width and height in rig units.
    pivot : (2,) float
        The plane point (in its default UVs, 0 to 1, v up) that sits at the offset's origin.
    offset : (5,) float
        ``(tx, ty, angle, sx, sy)`` of the plane relative to its joint.
    depth : float
        Drawing order: higher is drawn on top.
    """

    name: str
    joint: int | str
    image: np.ndarray
    sheet: SpriteSheet
    frames: Sequence[int] = (0,)
    durations: Sequence[float] | None = None
    mode: str = "loop"
    size: Sequence[float] = (1.0, 1.0)
    pivot: Sequence[float] = (0.5, 0.5)
    offset: Sequence[float] = (0.0, 0.0, 0.0, 1.0, 1.0)
    depth: float = 0.0

    def __post_init__(self):
        self.frames = tuple(int(f) for f in self.frames)
        if not self.frames:
            raise CutoutError(f"part {self.name!r}: frames is empty; give at least one cell index")
        self.sheet.uv_offset(np.array(self.frames))  # raises SpriteError on a bad index
        if self.durations is None:
            self.durations = (0.125,) * len(self.frames)
        self.durations = tuple(float(d) for d in self.durations)
        if len(self.durations) != len(self.frames):
            raise CutoutError(
                f"part {self.name!r}: {len(self.frames)} frames but {len(self.durations)} durations; give one per frame"
            )
        self.size = np.asarray(self.size, dtype=np.float64)
        self.pivot = np.asarray(self.pivot, dtype=np.float64)
        if self.size.shape != (2,) or np.any(self.size <= 0):
            raise CutoutError(f"part {self.name!r}: size {self.size.tolist()} must be two positive numbers")
        self.offset = _channels(self.offset, None, f"part {self.name!r} offset")
        self.image = self.sheet.check_image(self.image)

    @property
    def animated(self) -> bool:
        """True when the part plays more than one frame (and so needs a controller)."""
        return len(self.frames) > 1

    def plane_matrix(self) -> np.ndarray:
        r"""``(4, 4)`` the plane relative to its joint, :math:`P = T R S\,\cdot\,\operatorname{diag}(w, h)\,T(-pivot)`,
        mapping default UVs (0 to 1) to joint space."""
        geom = np.eye(4)
        geom[0, 0], geom[1, 1] = self.size
        geom[:2, 3] = -self.pivot * self.size
        return pose2d_matrices(self.offset) @ geom


class CutoutRig:
    r"""A cut-out character: a hierarchy of joints, key poses on a loop, and sprite parts.

    Parameters
    ----------
    hierarchy : Hierarchy
        n joints, parents first.
    key_poses : (k, n, 5) float
        Local pose channels ``(tx, ty, angle, sx, sy)`` of every joint in each of k key poses.
    key_durations : sequence of float
        Seconds from each key pose to the next (k of them; on a loop the last one leads back to the
        first).
    parts : sequence of SpritePart
    interpolation : {"catmull-rom", "linear", "step"}
        How the skeleton goes from key pose to key pose.
    mode : {"loop", "pingpong", "clamp"}
        The skeleton controller's mode; Catmull-Rom wraps its neighbours only for "loop".
    name : str

    Attributes
    ----------
    skeleton_controller : KeyframeController
        Over the key poses.
    part_controllers : dict of str to KeyframeController
        One for every animated part.
    """

    def __init__(self, hierarchy: Hierarchy, key_poses, key_durations, parts: Sequence[SpritePart] = (),
                 interpolation: str = "catmull-rom", mode: str = "loop", name: str = ""):
        if not isinstance(hierarchy, Hierarchy):
            raise CutoutError(f"hierarchy: expected a Hierarchy, got {type(hierarchy).__name__}")
        self.hierarchy = hierarchy
        n = len(hierarchy)
        self.key_poses = _channels(key_poses, n, "key_poses")
        if self.key_poses.ndim != 3:
            raise CutoutError(f"key_poses: expected (k, {n}, 5), got {self.key_poses.shape}")
        k = self.key_poses.shape[0]
        if len(tuple(key_durations)) != k:
            raise CutoutError(f"{k} key poses but {len(tuple(key_durations))} key durations; give one per key pose")
        if interpolation not in ("catmull-rom", "linear", "step"):
            raise CutoutError(f"interpolation: {interpolation!r} is not 'catmull-rom', 'linear' or 'step'")
        self.interpolation = interpolation
        self.skeleton_controller = KeyframeController(key_durations, mode)
        self.name = name
        self.parts: list[SpritePart] = []
        self._part_joint: list[int] = []
        self.part_controllers: dict[str, KeyframeController] = {}
        for part in parts:
            self.add_part(part)

    def add_part(self, part: SpritePart) -> None:
        """Attach a part to its joint (and give it a controller if it is animated)."""
        if not isinstance(part, SpritePart):
            raise CutoutError(f"expected a SpritePart, got {type(part).__name__}")
        if any(p.name == part.name for p in self.parts):
            raise CutoutError(f"part name {part.name!r} is used twice; names must be unique")
        try:
            j = self.hierarchy.index(part.joint)
        except Exception:
            raise CutoutError(
                f"part {part.name!r}: joint {part.joint!r} is not in the hierarchy ({', '.join(self.hierarchy.names)})"
            ) from None
        self.parts.append(part)
        self._part_joint.append(j)
        if part.animated:
            self.part_controllers[part.name] = KeyframeController(part.durations, part.mode)

    # ------------------------------------------------------------------ controllers

    @property
    def controllers(self) -> list[KeyframeController]:
        """Every keyframe controller: the skeleton's first, then one per animated part."""
        return [self.skeleton_controller, *self.part_controllers.values()]

    @property
    def controller_count(self) -> int:
        """The slides' "how many keyframe controllers?": 1 (skeleton) + number of animated parts."""
        return len(self.controllers)

    def update(self, dt: float) -> "CutoutRig":
        """Advance every controller by ``dt`` seconds (each at its own rate); returns self."""
        for c in self.controllers:
            c.update(dt)
        return self

    def seek(self, time: float) -> "CutoutRig":
        """Put every controller at ``time`` seconds from the start; returns self."""
        for c in self.controllers:
            c.seek(time)
        return self

    # ------------------------------------------------------------------ the skeleton

    @property
    def pose_parameter(self) -> float:
        """Where the skeleton is on its key poses: ``current + param`` (key pose i at i)."""
        c = self.skeleton_controller
        return c.current + c.param

    def local_channels(self, s: float | None = None) -> np.ndarray:
        """``(n, 5)`` the interpolated local pose at key parameter ``s`` (default: the controller's)."""
        s = self.pose_parameter if s is None else s
        loop = self.skeleton_controller.mode == "loop"
        return sample_keys(self.key_poses, s, self.interpolation, loop=loop)

    def local_matrices(self, s: float | None = None) -> np.ndarray:
        """``(n, 4, 4)`` local joint transforms T R S of the current (or given) pose."""
        return pose2d_matrices(self.local_channels(s))

    def world_matrices(self, s: float | None = None) -> np.ndarray:
        """``(n, 4, 4)`` K, the joints' world transforms by forward kinematics."""
        return forward_kinematics(self.hierarchy, self.local_matrices(s))

    # ------------------------------------------------------------------ the parts

    def part_joint(self, part: int | str) -> int:
        """Joint index of a part (by index or name)."""
        return self._part_joint[self.part_index(part)]

    def part_index(self, part: int | str) -> int:
        if isinstance(part, str):
            for i, p in enumerate(self.parts):
                if p.name == part:
                    return i
            raise CutoutError(f"no part named {part!r}; parts: {', '.join(p.name for p in self.parts)}")
        if not 0 <= int(part) < len(self.parts):
            raise CutoutError(f"part index {part} is out of range 0..{len(self.parts) - 1}")
        return int(part)

    def part_world_matrices(self, s: float | None = None, K: np.ndarray | None = None) -> np.ndarray:
        r"""``(p, 4, 4)`` each plane's world matrix :math:`K_{joint}\,P_{part}` (default UVs to world).

        ``K``, the joints' world transforms of the pose (:meth:`world_matrices`), if the caller has them.
        """
        if K is None:
            K = self.world_matrices(s)
        return K[np.asarray(self._part_joint, dtype=np.int64)] @ self.plane_matrices()

    def plane_matrices(self) -> np.ndarray:
        """``(p, 4, 4)`` every part's :meth:`SpritePart.plane_matrix`, in one batch."""
        if not self.parts:
            return np.zeros((0, 4, 4))
        size = np.array([p.size for p in self.parts], dtype=np.float64)
        pivot = np.array([p.pivot for p in self.parts], dtype=np.float64)
        geom = np.broadcast_to(np.eye(4), (len(self.parts), 4, 4)).copy()
        geom[:, 0, 0], geom[:, 1, 1] = size[:, 0], size[:, 1]
        geom[:, :2, 3] = -pivot * size
        return pose2d_matrices(np.array([p.offset for p in self.parts], dtype=np.float64)) @ geom

    def part_corners(self, s: float | None = None) -> np.ndarray:
        """``(p, 4, 2)`` world corners of each plane at default UVs (0,0), (1,0), (1,1), (0,1)."""
        W = self.part_world_matrices(s)
        uv = np.array([[0, 0, 0, 1], [1, 0, 0, 1], [1, 1, 0, 1], [0, 1, 0, 1]], dtype=np.float64)
        return np.einsum("pij,cj->pci", W, uv)[..., :2]

    def part_frames(self) -> list[int]:
        """The sheet cell each part shows now (its controller's current frame)."""
        out = []
        for p in self.parts:
            c = self.part_controllers.get(p.name)
            out.append(p.frames[c.current] if c is not None else p.frames[0])
        return out

    def __repr__(self) -> str:
        return (
            f"CutoutRig({self.name!r}, {len(self.hierarchy)} joints, {self.key_poses.shape[0]} key poses, "
            f"{len(self.parts)} parts, {self.controller_count} keyframe controllers)"
        )


def world_matrices_without_inherited_scale(hierarchy: Hierarchy, local) -> np.ndarray:
    r"""Forward kinematics with scale inheritance switched off for every joint (Spine's "noScale").

    A child still sits where its parent's full world matrix puts its offset, but its axes follow only
    the parent's world *rotation*:

    .. math:: K_n = \begin{pmatrix} R(K_{parent})\,A_n & K_{parent}\,t_n \\ 0 & 1 \end{pmatrix},
              \qquad L_n = \begin{pmatrix} A_n & t_n \\ 0 & 1 \end{pmatrix},

    with :math:`R(K)` the rotation of K's 3x3 block (its polar factor). Plain FK,
    :math:`K_n = K_{parent} L_n`, hands a parent's non-uniform scale to the child's rotated axes, which
    shears them; here only a joint's own scale reaches its axes.

    Parameters
    ----------
    hierarchy : Hierarchy
    local : (n, 4, 4) float
        Local joint transforms (parents first, as in the hierarchy).

    Returns
    -------
    K : (n, 4, 4) float
    """
    L = np.asarray(local, dtype=np.float64)
    if L.shape != (len(hierarchy.parents), 4, 4):
        raise CutoutError(f"local: expected ({len(hierarchy.parents)}, 4, 4) joint matrices, got {L.shape}")
    K = np.empty_like(L)
    for n, p in enumerate(hierarchy.parents):
        if p < 0:
            K[n] = L[n]
            continue
        u, _, vt = np.linalg.svd(K[p, :3, :3])
        K[n] = np.eye(4)
        K[n, :3, :3] = (u @ vt) @ L[n, :3, :3]
        K[n, :3, 3] = K[p, :3, :3] @ L[n, :3, 3] + K[p, :3, 3]
    return K
