r"""Read a Godot 4 text scene (``.tscn``): the cut-out character of chapter 02.

What a cut-out needs from the scene: the ``Bone2D`` skeleton under a ``Skeleton2D`` with its rest
transforms, the ``Polygon2D`` parts with their atlas polygons and bone weights, and the value tracks of
its animations. :func:`read_godot_scene` returns a :class:`GodotScene`, which samples those tracks and
skins the parts with 2D linear blend skinning, :math:`v' = \sum_b w_b\,S_b\,v`, :math:`S_b = K_b B_b`.

Coordinates are Godot's: x right, **y down**, positive angles turn clockwise on screen. The rig model
that the course builds by hand (:class:`~coursekit.cutout.CutoutRig`) lives in :mod:`coursekit.cutout`;
this module is the reader, in the I/O layer beside the glTF and MD5 readers (see ARCHITECTURE.md).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..animation import Clip, Track
from ..cutout import pose2d_matrices
from ..errors import AnimationError, CutoutError
from ..hierarchy import Hierarchy, forward_kinematics

__all__ = [
    "GodotBone",
    "GodotPart",
    "GodotTrack",
    "GodotAnimation",
    "GodotScene",
    "LOOP_MODES",
    "PROPERTIES",
    "read_godot_scene",
    "affine2d_to_matrix",
]


def affine2d_to_matrix(a) -> np.ndarray:
    """Embed ``(..., 3, 3)`` or ``(..., 2, 3)`` 2D affine matrices into ``(..., 4, 4)`` (z untouched)."""
    a = np.asarray(a, dtype=np.float64)
    out = np.zeros(a.shape[:-2] + (4, 4))
    out[..., :2, :2] = a[..., :2, :2]
    out[..., :2, 3] = a[..., :2, 2]
    out[..., 2, 2] = out[..., 3, 3] = 1.0
    return out


def _trs2d(position, rotation, scale) -> np.ndarray:
    """Godot's Node2D transform: translate * rotate * scale, as a 4x4 (y down, angle clockwise on screen)."""
    return pose2d_matrices(np.concatenate([np.asarray(position, float), [float(rotation)], np.asarray(scale, float)]))


@dataclass
class GodotBone:
    """A Bone2D: its name, path below the Skeleton2D, parent index, rest and scene transforms."""

    name: str
    path: str
    parent: int
    rest: np.ndarray  # (4, 4) local rest (bind) transform
    position: np.ndarray  # (2,) scene (posed) values, as saved
    rotation: float  # radians
    scale: np.ndarray  # (2,)


@dataclass
class GodotPart:
    """A Polygon2D part: atlas polygon, its sub-polygons and per-vertex bone weights."""

    name: str
    position: np.ndarray  # (2,) node position in the Sprite2D frame
    offset: np.ndarray  # (2,) Polygon2D.offset added to every vertex
    polygon: np.ndarray  # (v, 2) vertex positions (local)
    uv: np.ndarray  # (v, 2) atlas pixel coordinates
    polygons: list[np.ndarray]  # index lists of the sub-polygons
    weights: np.ndarray  # (v, n_bones) bone weights, rows sum to 1 where any weight is given
    texture: str

    def rest_vertices(self) -> np.ndarray:
        """``(v, 2)`` vertices in skeleton space in the rest pose: position + offset + polygon."""
        return self.polygon + self.offset + self.position


@dataclass
class GodotTrack:
    """A value track: which bone, which property, key times and values."""

    bone: str
    property: str
    type: str
    interp: int
    update: int
    times: np.ndarray
    values: np.ndarray  # (k,) or (k, 2)
    transitions: np.ndarray


#: Godot 4's ``loop_mode`` values and the clip wrap modes they are (1 loops back to the start at the length).
LOOP_MODES = {0: "clamp", 1: "repeat", 2: "pingpong"}
#: The bone properties a cut-out clip animates, and the ``Track.path`` each becomes.
PROPERTIES = ("position", "rotation", "rotation_degrees", "scale")


@dataclass
class GodotAnimation:
    """An ``Animation`` resource as read: length (seconds), Godot's ``loop_mode`` and its value tracks."""

    name: str
    length: float
    loop_mode: int
    tracks: list[GodotTrack] = field(default_factory=list)

    @property
    def keys(self) -> dict:
        """``{(bone, property): (times, values)}`` of every track."""
        return {(t.bone, t.property): (t.times, t.values) for t in self.tracks}

    def clip(self, hierarchy: Hierarchy) -> Clip:
        """The animation as a :class:`~coursekit.animation.Clip` of 2D channels on the bones of ``hierarchy`` (the same
        object again while nothing it reads has changed).

        Each track targets its bone's index and its property as the path: ``"position"`` and
        ``"scale"`` ``(k, 2)``, ``"rotation"`` (radians) and ``"rotation_degrees"`` ``(k,)``.
        Interpolation 0 (nearest) and discrete updates hold each key (``step``); 1 is ``linear``.
        ``loop_mode`` 0, 1, 2 wrap the time as ``clamp``, ``repeat`` and ``pingpong``.

        Raises
        ------
        CutoutError
            A track coursekit does not support (not a value track, a property other than position,
            rotation, rotation_degrees and scale, a cubic interpolation or an eased transition), one
            without keys or with unusable ones, or a loop mode other than 0, 1 and 2.
        """
        if self.loop_mode not in LOOP_MODES:
            raise CutoutError(f"animation {self.name!r}: loop_mode {self.loop_mode} is not supported (0, 1 or 2)")
        # a scene samples its clip every frame: build it again only when something it reads has changed
        stamp = (id(hierarchy), self.name, self.length, self.loop_mode, tuple(
            (id(t), t.bone, t.property, t.type, t.interp, t.update, id(t.times), id(t.values), id(t.transitions))
            for t in self.tracks))
        cached = self.__dict__.get("_clip")
        if cached is not None and cached[0] == stamp:
            return cached[1]
        tracks = []
        for track in self.tracks:
            where = f"animation {self.name!r}, track {track.bone}:{track.property}"
            if track.type != "value":
                raise CutoutError(f"{where}: track type {track.type!r} is not supported (only 'value' tracks)")
            if track.property not in PROPERTIES:
                raise CutoutError(f"{where}: property {track.property!r} is not supported (position, rotation[_degrees], scale)")
            if track.interp not in (0, 1):
                raise CutoutError(f"{where}: interpolation {track.interp} is not supported (0 nearest, 1 linear)")
            if np.any(track.transitions != 1.0):
                raise CutoutError(f"{where}: eased transitions {track.transitions.tolist()} are not supported (only 1, linear)")
            if len(track.times) == 0:
                raise CutoutError(f"{where}: has no keys")
            step = track.interp == 0 or track.update == 1
            out = Track(hierarchy.index(track.bone), track.property, track.times, track.values, "step" if step else "linear")
            try:
                out.check((2,) if track.property in ("position", "scale") else ())
            except AnimationError as e:
                raise CutoutError(f"{where}: {e}") from None
            tracks.append(out)
        clip = Clip(self.name, tracks, float(self.length), LOOP_MODES[self.loop_mode])
        self.__dict__["_clip"] = (stamp, clip)
        return clip


@dataclass
class GodotScene:
    """What coursekit reads from a Godot 4 cut-out scene: skeleton, parts and animations.

    Coordinates are Godot's 2D ones: x right, **y down**, positive angles turn clockwise on screen.
    """

    path: Path
    bones: list[GodotBone]
    hierarchy: Hierarchy
    parts: list[GodotPart]
    animations: dict[str, GodotAnimation]
    texture_path: Path | None

    @property
    def rest_local(self) -> np.ndarray:
        """``(n, 4, 4)`` local rest transforms of the bones."""
        return np.array([b.rest for b in self.bones])

    def rest_world(self) -> np.ndarray:
        """``(n, 4, 4)`` the rest (bind) pose world transforms, skeleton space."""
        return forward_kinematics(self.hierarchy, self.rest_local)

    def bind_matrices(self) -> np.ndarray:
        """``(n, 4, 4)`` B, the inverses of the rest world transforms."""
        return np.linalg.inv(self.rest_world())

    def pose_local(self, animation: str | None = None, time: float = 0.0) -> np.ndarray:
        """``(n, 4, 4)`` local bone transforms: the scene's saved pose, overridden by an animation's tracks at ``time``.

        Raises
        ------
        CutoutError
            An unknown animation, or a track coursekit does not support (not a value track, a
            property other than position, rotation, rotation_degrees and scale, a cubic
            interpolation or an eased transition).
        """
        pos = np.array([b.position for b in self.bones], dtype=np.float64)
        rot = np.array([b.rotation for b in self.bones], dtype=np.float64)
        scl = np.array([b.scale for b in self.bones], dtype=np.float64)
        if animation is not None:
            if animation not in self.animations:
                raise CutoutError(f"no animation {animation!r}; the scene has {', '.join(self.animations)}")
            clip = self.animations[animation].clip(self.hierarchy)
            channels = {"position": pos, "rotation": rot, "scale": scl}
            for track, v in zip(clip.tracks, clip.values(time)):
                if track.path == "rotation_degrees":
                    rot[track.node] = np.radians(v)
                else:
                    channels[track.path][track.node] = v
        return pose2d_matrices(np.concatenate([pos, rot[:, None], scl], axis=1)).reshape(-1, 4, 4)

    def pose_world(self, animation: str | None = None, time: float = 0.0) -> np.ndarray:
        """``(n, 4, 4)`` K, world transforms of the (animated) pose."""
        return forward_kinematics(self.hierarchy, self.pose_local(animation, time))

    def skin_matrices(self, animation: str | None = None, time: float = 0.0) -> np.ndarray:
        """``(n, 4, 4)`` S = K B for every bone."""
        return self.pose_world(animation, time) @ self.bind_matrices()

    def part_vertices(self, part: int | str, animation: str | None = None, time: float = 0.0,
                      S: np.ndarray | None = None) -> np.ndarray:
        r"""``(v, 2)`` a part's vertices in the pose, :math:`v' = \sum_b w_b\,S_b\,v` (2D linear blend skinning).

        Vertices without any weight keep their rest position. ``S``, if given, is
        :meth:`skin_matrices` of the pose, made once for all the parts of a frame.
        """
        p = self._part(part)
        S = self.skin_matrices(animation, time) if S is None else S
        v = p.rest_vertices()
        vh = np.concatenate([v, np.zeros((len(v), 1)), np.ones((len(v), 1))], axis=1)
        moved = np.einsum("bij,vj->vbi", S, vh)[..., :2]  # (v, b, 2)
        w = p.weights
        out = np.einsum("vb,vbi->vi", w, moved)
        none = w.sum(axis=1) == 0
        out[none] = v[none]
        return out

    def _part(self, part: int | str) -> GodotPart:
        if isinstance(part, str):
            for p in self.parts:
                if p.name == part:
                    return p
            raise CutoutError(f"no part {part!r}; parts: {', '.join(p.name for p in self.parts)}")
        return self.parts[int(part)]

    def __repr__(self) -> str:
        return (
            f"GodotScene({self.path.name}: {len(self.bones)} bones, {len(self.parts)} parts, "
            f"animations {', '.join(self.animations)})"
        )


_SECTION = re.compile(r"^\[(\w+)([^\]]*)\]\s*$", re.M)
_ATTR = re.compile(r'(\w+)=("(?:[^"\\]|\\.)*"|[^\s\]]+)')
_NUM = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)"


def _floats(text: str, where: str) -> np.ndarray:
    text = re.sub(r"[A-Za-z_]\w*\(", "(", text)  # drop constructor names such as Vector2( before reading numbers
    try:
        return np.array([float(x) for x in re.findall(_NUM, text)], dtype=np.float64)
    except ValueError:  # pragma: no cover - the regex only matches numbers
        raise CutoutError(f"{where}: cannot read numbers from {text[:60]!r}") from None


def _sections(text: str) -> list[tuple[str, dict, dict]]:
    """Split a .tscn into (kind, header attributes, {property: raw value}) sections."""
    heads = list(_SECTION.finditer(text))
    out = []
    for k, m in enumerate(heads):
        attrs = {a: v.strip('"') for a, v in _ATTR.findall(m.group(2))}
        body = text[m.end(): heads[k + 1].start() if k + 1 < len(heads) else len(text)]
        props: dict[str, str] = {}
        key, buf, depth = None, [], 0
        for line in body.splitlines():
            if key is None:
                if not line.strip():
                    continue
                if " = " not in line:
                    raise CutoutError(f"section [{m.group(1)}{m.group(2)}]: cannot read line {line[:60]!r}")
                key, value = line.split(" = ", 1)
                buf = [value]
            else:
                buf.append(line)
            joined = "\n".join(buf)
            depth = joined.count("{") + joined.count("[") + joined.count("(") - joined.count("}") - joined.count("]") - joined.count(")")
            if depth <= 0:
                props[key.strip()] = joined.strip()
                key, buf = None, []
        if key is not None:
            raise CutoutError(f"section [{m.group(1)}{m.group(2)}]: value of {key!r} is not closed")
        out.append((m.group(1), attrs, props))
    return out


def _vec2(raw: str | None, default, where: str) -> np.ndarray:
    if raw is None:
        return np.asarray(default, dtype=np.float64)
    if not raw.startswith("Vector2("):
        raise CutoutError(f"{where}: expected Vector2(x, y), got {raw[:40]!r}")
    v = _floats(raw, where)
    if v.shape != (2,):
        raise CutoutError(f"{where}: expected 2 numbers in {raw!r}")
    return v


def _packed_vec2(raw: str, where: str) -> np.ndarray:
    if not raw.startswith("PackedVector2Array("):
        raise CutoutError(f"{where}: expected PackedVector2Array(...), got {raw[:40]!r}")
    v = _floats(raw[len("PackedVector2Array"):], where)
    if v.size % 2:
        raise CutoutError(f"{where}: odd number of coordinates ({v.size})")
    return v.reshape(-1, 2)


def read_godot_scene(path) -> GodotScene:
    """Read the skeleton, Polygon2D parts and animations of a Godot 4 text scene (``.tscn``, format 3).

    Read: ``Bone2D`` nodes under a ``Skeleton2D`` (name, parent, ``rest`` Transform2D, position,
    rotation, scale), ``Polygon2D`` nodes with a skeleton (position, offset, polygon, uv, polygons,
    bones with weights), ``Animation`` sub-resources (length, loop_mode, and value tracks with their
    key times, values, interpolation and transitions) named through the ``AnimationLibrary``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    GodotScene

    Raises
    ------
    CutoutError
        If the file is not a Godot 4 text scene, has no Skeleton2D with Bone2D nodes, a bone's parent
        path does not resolve, a part gives non-zero weights to a bone that is not in the skeleton,
        array lengths disagree, or a value cannot be read. Unsupported track types and properties are
        kept and raise when sampled (:meth:`GodotScene.pose_local`).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise CutoutError(f"{path}: cannot read ({e.strerror})") from None
    first = text.lstrip().split("\n", 1)[0]
    if not first.startswith("[gd_scene"):
        raise CutoutError(f"{path}: not a Godot text scene (first line {first[:50]!r}, expected [gd_scene ...])")
    fmt = re.search(r"format=(\d+)", first)
    if not fmt or fmt.group(1) != "3":
        raise CutoutError(f"{path}: Godot scene format {fmt.group(1) if fmt else '?'} is not supported; only format=3 (Godot 4)")
    sections = _sections(text)

    ext = {a.get("id"): a for kind, a, _ in sections if kind == "ext_resource"}
    anim_res = {a["id"]: p for kind, a, p in sections if kind == "sub_resource" and a.get("type") == "Animation"}
    names_by_id: dict[str, str] = {}
    for kind, a, p in sections:
        if kind == "sub_resource" and a.get("type") == "AnimationLibrary" and "_data" in p:
            for nm, rid in re.findall(r'&?"([^"]+)":\s*SubResource\("([^"]+)"\)', p["_data"]):
                names_by_id[rid] = nm

    nodes = [(a, p) for kind, a, p in sections if kind == "node"]
    skel = [(a, p) for a, p in nodes if a.get("type") == "Skeleton2D"]
    if not skel:
        raise CutoutError(f"{path}: no Skeleton2D node; a cut-out rig needs one with Bone2D children")
    sk = skel[0][0]
    skel_path = sk["name"] if sk.get("parent", ".") == "." else f"{sk['parent']}/{sk['name']}"
    if "parent" not in sk:
        skel_path = "."

    bones: list[GodotBone] = []
    index: dict[str, int] = {}
    for a, p in nodes:
        if a.get("type") != "Bone2D":
            continue
        parent = a.get("parent", "")
        if not (parent == skel_path or parent.startswith(skel_path + "/")):
            raise CutoutError(f"bone {a['name']!r}: parent {parent!r} is not below the Skeleton2D {skel_path!r}")
        rel_parent = parent[len(skel_path) + 1:] if parent != skel_path else ""
        bpath = f"{rel_parent}/{a['name']}" if rel_parent else a["name"]
        if rel_parent and rel_parent not in index:
            raise CutoutError(f"bone {a['name']!r}: parent bone {rel_parent!r} is not listed before it")
        where = f"bone {bpath!r}"
        rest_raw = p.get("rest")
        if rest_raw is None:
            raise CutoutError(f"{where}: has no rest transform")
        if not rest_raw.startswith("Transform2D("):
            raise CutoutError(f"{where}: rest {rest_raw[:40]!r} is not a Transform2D")
        r = _floats(rest_raw[len("Transform2D"):], where)
        if r.shape != (6,):
            raise CutoutError(f"{where}: Transform2D needs 6 numbers, got {r.size}")
        # Transform2D(x.x, x.y, y.x, y.y, origin.x, origin.y): the columns of the 2x3 matrix.
        rest = affine2d_to_matrix(np.array([[r[0], r[2], r[4]], [r[1], r[3], r[5]]]))
        for key in p:
            if key in ("skew",) and float(p[key]) != 0.0:
                raise CutoutError(f"{where}: skew {p[key]} is not supported")
        rot = float(p["rotation"]) if "rotation" in p else 0.0
        bones.append(
            GodotBone(
                name=a["name"], path=bpath, parent=index[rel_parent] if rel_parent else -1, rest=rest,
                position=_vec2(p.get("position"), (0, 0), where + " position"), rotation=rot,
                scale=_vec2(p.get("scale"), (1, 1), where + " scale"),
            )
        )
        index[bpath] = len(bones) - 1
    if not bones:
        raise CutoutError(f"{path}: the Skeleton2D has no Bone2D nodes")
    names = [b.name for b in bones]
    if len(set(names)) != len(names):
        raise CutoutError(f"{path}: bone names repeat; coursekit names joints by their Bone2D name")
    hierarchy = Hierarchy(names, [b.parent for b in bones])

    parts: list[GodotPart] = []
    for a, p in nodes:
        if a.get("type") != "Polygon2D":
            continue
        where = f"part {a['name']!r}"
        poly = _packed_vec2(p.get("polygon", "PackedVector2Array()"), where + " polygon")
        uv = _packed_vec2(p["uv"], where + " uv") if "uv" in p else poly.copy()
        if len(uv) != len(poly):
            raise CutoutError(f"{where}: {len(poly)} polygon vertices but {len(uv)} uvs")
        subs = [np.array(_floats(s, where), dtype=np.int64) for s in re.findall(r"PackedInt32Array\(([^)]*)\)", p.get("polygons", ""))]
        if not subs:
            subs = [np.arange(len(poly))]
        for s in subs:
            if s.size and (s.min() < 0 or s.max() >= len(poly)):
                raise CutoutError(f"{where}: sub-polygon index {int(s.max())} is out of range 0..{len(poly) - 1}")
        weights = np.zeros((len(poly), len(bones)))
        for bname, wtxt in re.findall(r'"([^"]+)",\s*PackedFloat32Array\(([^)]*)\)', p.get("bones", "")):
            w = _floats(wtxt, where)
            if len(w) != len(poly):
                raise CutoutError(f"{where}: bone {bname!r} has {len(w)} weights for {len(poly)} vertices")
            if bname not in index:
                if np.any(w != 0):
                    raise CutoutError(f"{where}: weights for bone {bname!r}, which is not in the skeleton")
                continue  # Godot keeps stale, all-zero entries for renamed bones
            weights[:, index[bname]] += w
        total = weights.sum(axis=1, keepdims=True)
        weights = np.divide(weights, total, out=np.zeros_like(weights), where=total > 0)
        tex = ""
        m = re.search(r'ExtResource\("([^"]+)"\)', p.get("texture", ""))
        if m and m.group(1) in ext:
            tex = ext[m.group(1)].get("path", "")
        parts.append(
            GodotPart(
                name=a["name"], position=_vec2(p.get("position"), (0, 0), where + " position"),
                offset=_vec2(p.get("offset"), (0, 0), where + " offset"), polygon=poly, uv=uv,
                polygons=subs, weights=weights, texture=tex,
            )
        )

    animations: dict[str, GodotAnimation] = {}
    for rid, p in anim_res.items():
        name = names_by_id.get(rid, f"animation_{rid}")
        anim = GodotAnimation(name=name, length=float(p.get("length", 1.0)), loop_mode=int(p.get("loop_mode", 0)))
        k = 0
        while f"tracks/{k}/type" in p:
            pre = f"tracks/{k}/"
            where = f"animation {name!r} track {k}"
            node_path = re.search(r'NodePath\("([^"]*)"\)', p.get(pre + "path", ""))
            if not node_path or ":" not in node_path.group(1):
                raise CutoutError(f"{where}: path {p.get(pre + 'path')!r} is not NodePath(\"node:property\")")
            node, prop = node_path.group(1).rsplit(":", 1)
            bone = node.rsplit("/", 1)[-1]
            if bone not in hierarchy.names:
                raise CutoutError(f"{where}: animates {node!r}, which is not a bone of the skeleton")
            keys = p.get(pre + "keys", "{}")
            tm = re.search(r'"times":\s*PackedFloat32Array\(([^)]*)\)', keys)
            tr = re.search(r'"transitions":\s*PackedFloat32Array\(([^)]*)\)', keys)
            up = re.search(r'"update":\s*(\d+)', keys)
            vm = re.search(r'"values":\s*\[(.*)\]', keys, re.S)
            if not (tm and vm):
                raise CutoutError(f"{where}: keys have no times or values")
            times = _floats(tm.group(1), where)
            vtext = vm.group(1)
            if "Vector2(" in vtext:
                values = np.array([_floats(v, where) for v in re.findall(r"Vector2\(([^)]*)\)", vtext)])
            else:
                values = _floats(vtext, where)
            if len(values) != len(times):
                raise CutoutError(f"{where}: {len(times)} key times but {len(values)} values")
            if np.any(np.diff(times) < 0):
                raise CutoutError(f"{where}: key times are not increasing")
            anim.tracks.append(
                GodotTrack(
                    bone=bone, property=prop, type=p[pre + "type"].strip('"'), interp=int(p.get(pre + "interp", 1)),
                    update=int(up.group(1)) if up else 0, times=times, values=values,
                    transitions=_floats(tr.group(1), where) if tr else np.ones(len(times)),
                )
            )
            k += 1
        animations[name] = anim
    animations = dict(sorted(animations.items()))
    tex_path = None
    texs = [t for t in {p.texture for p in parts} if t]
    if texs:
        candidate = path.parent / Path(texs[0].replace("res://", "")).name
        tex_path = candidate if candidate.exists() else None
    return GodotScene(path=path, bones=bones, hierarchy=hierarchy, parts=parts, animations=animations, texture_path=tex_path)
