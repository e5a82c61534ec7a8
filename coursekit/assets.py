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

from .hierarchy import Hierarchy, Pose

__all__ = ["Track", "Clip", "Skin", "Primitive", "SkinnedAsset"]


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
