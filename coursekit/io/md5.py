r"""Read Doom 3 MD5 skinned characters: ``.md5mesh`` (skeleton and meshes) and ``.md5anim`` (clips).

The format, in the terms of the course:

- ``.md5mesh`` lists the joints of the **bind pose in model space** (not parent-relative): a position
  and the x, y, z of a unit quaternion each. The w is left out and recovered as
  :math:`w = -\sqrt{\max(0,\ 1 - x^2 - y^2 - z^2)}` (Doom 3's sign; the tests check it: the other sign
  tears the robot apart and disagrees with the animations' base frames).
- Each vertex has a range of **weights**; a weight names a joint, a bias and a position *in that
  joint's frame*. The bind-pose vertex is

  .. math:: v = \sum_i b_i \left(p_{j_i} + R_{j_i}\, w_i\right)

  which is the skinning equation with the bind world transform of joint :math:`j_i` in place of
  :math:`K`, and with :math:`w_i` playing the part of :math:`B_{j_i} v`. An exporter that starts from
  one mesh writes :math:`w_i = B_{j_i} v` exactly, so one bind position and bind pose matrices carry
  the same information; MD5 would also allow each influence its own position, which no bind pose
  matrix can express (:func:`md5_weight_spread` measures it).
- ``.md5anim`` gives a **base frame** of parent-relative joint transforms and, per frame, only the
  components that its flags select (bits Tx, Ty, Tz, Qx, Qy, Qz in that order from ``startIndex``).

:func:`load_md5` converts to a :class:`~coursekit.assets.SkinnedAsset`: hierarchy from the joints, base
pose = the local transforms of the model-space bind joints, inverse bind matrices = the inverses of
the bind world matrices, per-vertex joints and weights (k = the largest weight count of any vertex,
biases renormalized to sum to 1), triangles turned counter-clockwise (MD5 lists them clockwise seen
from outside; the course, like glTF, takes counter-clockwise as the front), area-weighted vertex
normals (MD5 stores none; Doom 3 computes them at run time), and one clip per animation with
LINEAR translation and rotation tracks of every joint at the frame times :math:`f / \text{frameRate}`
(Doom 3 interpolates between frames: lerp and slerp). A clip lasts :math:`(\text{numFrames} - 1) / \text{frameRate}` seconds.
MD5 has no mesh node: every primitive is given node 0, whose transform skinning ignores anyway.

Malformed files raise :class:`~coursekit.errors.MD5Error` naming the file and the line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..assets import Clip, Primitive, Skin, SkinnedAsset, Track
from ..errors import MD5Error
from ..hierarchy import Hierarchy, Pose
from ..transforms import quat_conjugate, quat_multiply, quat_rotate, rigid_inverse, trs_to_matrix

__all__ = [
    "MD5Mesh",
    "MD5MeshFile",
    "MD5Anim",
    "read_md5mesh",
    "read_md5anim",
    "md5_quaternion",
    "md5_frame_local",
    "md5_model_joints",
    "md5_positions",
    "md5_weight_spread",
    "vertex_normals",
    "load_md5",
]

_TOKEN = re.compile(r'"[^"]*"|//.*|[(){}]|[^\s(){}"]+|"')


@dataclass
class MD5Mesh:
    """One ``mesh { }`` block of an ``.md5mesh``: vertices, triangles and weights (indices as in the file)."""

    shader: str
    uvs: np.ndarray  # (v, 2)
    weight_start: np.ndarray  # (v,)
    weight_count: np.ndarray  # (v,)
    triangles: np.ndarray  # (t, 3)
    weight_joint: np.ndarray  # (w,)
    weight_bias: np.ndarray  # (w,)
    weight_position: np.ndarray  # (w, 3)


@dataclass
class MD5MeshFile:
    """An ``.md5mesh``: the bind-pose joints in model space and the meshes."""

    path: Path
    names: list[str]
    parents: np.ndarray  # (n,)
    positions: np.ndarray  # (n, 3) model space
    orientations: np.ndarray  # (n, 4) (w, x, y, z), model space
    meshes: list[MD5Mesh] = field(default_factory=list)


@dataclass
class MD5Anim:
    """An ``.md5anim``: hierarchy with flags, base frame (parent-relative) and the frames' components."""

    path: Path
    frame_rate: float
    names: list[str]
    parents: np.ndarray  # (n,)
    flags: np.ndarray  # (n,)
    start: np.ndarray  # (n,)
    base_positions: np.ndarray  # (n, 3)
    base_orientations: np.ndarray  # (n, 3) x, y, z as in the file
    frames: np.ndarray  # (F, numAnimatedComponents)
    bounds: np.ndarray  # (F, 2, 3)
    hierarchy_lines: list[int] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def frame_count(self) -> int:
        return self.frames.shape[0]


class _Tokens:
    def __init__(self, path: Path):
        self.path = path
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            raise MD5Error(f"{path}: no such file") from None
        except OSError as e:
            raise MD5Error(f"{path}: cannot read ({e.strerror or e})") from None
        self.toks: list[tuple[str, int]] = []
        for ln, line in enumerate(text.splitlines(), start=1):
            for m in _TOKEN.finditer(line):
                t = m.group(0)
                if t.startswith("//"):
                    break
                if t == '"':
                    raise MD5Error(f"{path.name}: line {ln}: unterminated string")
                self.toks.append((t, ln))
        self.i = 0
        self.last_line = len(text.splitlines())

    def error(self, msg: str, line: int | None = None) -> MD5Error:
        if line is None:
            line = self.toks[self.i][1] if self.i < len(self.toks) else self.last_line
        return MD5Error(f"{self.path.name}: line {line}: {msg}")

    def peek(self) -> str | None:
        return self.toks[self.i][0] if self.i < len(self.toks) else None

    @property
    def line(self) -> int:
        return self.toks[self.i][1] if self.i < len(self.toks) else self.last_line

    def next(self, what: str) -> str:
        if self.i >= len(self.toks):
            raise self.error(f"unexpected end of file, expected {what}")
        t = self.toks[self.i][0]
        self.i += 1
        return t

    def expect(self, word: str) -> None:
        t = self.next(repr(word))
        if t != word:
            self.i -= 1
            raise self.error(f"expected {word!r}, got {t!r}")

    def integer(self, what: str, lo: int | None = None, hi: int | None = None) -> int:
        t = self.next(what)
        try:
            v = int(t)
        except ValueError:
            self.i -= 1
            raise self.error(f"{what}: expected an integer, got {t!r}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            self.i -= 1
            rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
            raise self.error(f"{what} is {v}, out of range ({rng})")
        return v

    def number(self, what: str) -> float:
        t = self.next(what)
        try:
            v = float(t)
        except ValueError:
            self.i -= 1
            raise self.error(f"{what}: expected a number, got {t!r}") from None
        if not np.isfinite(v):
            self.i -= 1
            raise self.error(f"{what} is {t}, not a finite number")
        return v

    def string(self, what: str) -> str:
        t = self.next(what)
        if len(t) < 2 or t[0] != '"' or t[-1] != '"':
            self.i -= 1
            raise self.error(f"{what}: expected a quoted string, got {t!r}")
        return t[1:-1]

    def vector(self, n: int, what: str) -> list[float]:
        self.expect("(")
        v = [self.number(f"{what} component {k}") for k in range(n)]
        self.expect(")")
        return v

    def header(self, kinds: list[str]) -> dict[str, int | float]:
        """``MD5Version 10``, ``commandline "..."`` and the ``numX`` counts, in any order."""
        self.expect("MD5Version")
        v = self.integer("MD5Version")
        if v != 10:
            raise self.error(f"MD5Version {v}; only version 10 (Doom 3) is supported", self.toks[self.i - 1][1])
        out: dict[str, int | float] = {}
        while self.peek() in (*kinds, "commandline"):
            key = self.next("a header field")
            if key == "commandline":
                self.string("commandline")
            elif key == "frameRate":
                out[key] = self.number(key)
            else:
                out[key] = self.integer(key, 0)
        for k in kinds:
            if k not in out:
                raise self.error(f"missing {k!r} in the header")
        return out


def md5_quaternion(xyz) -> np.ndarray:
    r"""Unit quaternions ``(w, x, y, z)`` from MD5's stored ``(x, y, z)``.

    .. math:: w = -\sqrt{\max(0,\; 1 - x^2 - y^2 - z^2)}

    The negative root is Doom 3's convention (``idCQuat::ToQuat``); a slightly non-unit ``(x, y, z)``
    gives ``w = 0`` and is then normalized.

    Parameters
    ----------
    xyz : (..., 3) float

    Returns
    -------
    q : (..., 4) float
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    t = 1.0 - np.sum(xyz * xyz, axis=-1, keepdims=True)
    w = -np.sqrt(np.maximum(t, 0.0))
    q = np.concatenate([w, xyz], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def read_md5mesh(path) -> MD5MeshFile:
    """Parse an ``.md5mesh`` file (no conversion; see :func:`load_md5`).

    Raises
    ------
    MD5Error
        Naming the file and the line of the first problem.
    """
    tk = _Tokens(Path(path))
    head = tk.header(["numJoints", "numMeshes"])
    nj, nm = int(head["numJoints"]), int(head["numMeshes"])
    if nj == 0:
        raise tk.error("numJoints is 0: a skinned mesh needs at least one joint")
    tk.expect("joints")
    tk.expect("{")
    names, parents, pos, rot = [], [], [], []
    seen: dict[str, int] = {}
    for j in range(nj):
        if tk.peek() == "}":
            raise tk.error(f"the joints block has {j} joints but numJoints is {nj}")
        line = tk.line
        name = tk.string(f"joint {j} name")
        p = tk.integer(f"joint {j} ({name!r}) parent", -1, j - 1)
        if not name or name in seen:
            raise tk.error(f"joint {j}: name {name!r} is empty or repeats joint {seen.get(name)}", line)
        seen[name] = j
        names.append(name)
        parents.append(p)
        pos.append(tk.vector(3, f"joint {j} position"))
        rot.append(tk.vector(3, f"joint {j} orientation"))
    if tk.peek() != "}":
        raise tk.error(f"more joints than numJoints ({nj})")
    tk.expect("}")
    meshes = []
    for m in range(nm):
        if tk.peek() != "mesh":
            raise tk.error(f"expected mesh {m} of {nm} ('mesh {{'), got {tk.peek()!r}")
        meshes.append(_read_mesh_block(tk, m, nj))
    if tk.peek() is not None:
        raise tk.error(f"unexpected {tk.peek()!r} after the last of {nm} meshes")
    if not meshes:
        raise tk.error("numMeshes is 0: nothing to skin")
    return MD5MeshFile(
        path=tk.path, names=names, parents=np.asarray(parents, dtype=np.int64),
        positions=np.asarray(pos, dtype=np.float64), orientations=md5_quaternion(rot), meshes=meshes,
    )


def _read_mesh_block(tk: _Tokens, m: int, nj: int) -> MD5Mesh:
    tk.expect("mesh")
    tk.expect("{")
    shader = ""
    counts: dict[str, int] = {}
    rows: dict[str, dict[int, tuple]] = {"vert": {}, "tri": {}, "weight": {}}
    lines: dict[str, dict[int, int]] = {"vert": {}, "tri": {}, "weight": {}}
    count_key = {"vert": "numverts", "tri": "numtris", "weight": "numweights"}
    while True:
        key = tk.next("'}' closing the mesh block")
        if key == "}":
            break
        line = tk.toks[tk.i - 1][1]
        if key == "shader":
            shader = tk.string("shader")
        elif key == "name":  # some exporters write a mesh name
            tk.string("mesh name")
        elif key in ("numverts", "numtris", "numweights"):
            if key in counts:
                raise tk.error(f"mesh {m}: {key} given twice", line)
            counts[key] = tk.integer(f"mesh {m} {key}", 0)
        elif key in rows:
            ck = count_key[key]
            if ck not in counts:
                raise tk.error(f"mesh {m}: {key} before {ck}", line)
            i = tk.integer(f"mesh {m} {key} index", 0, counts[ck] - 1)
            if i in rows[key]:
                raise tk.error(f"mesh {m}: {key} {i} is given twice (first on line {lines[key][i]})", line)
            if key == "vert":
                uv = tk.vector(2, f"vert {i} texture coordinates")
                row = (uv, tk.integer(f"vert {i} startWeight", 0), tk.integer(f"vert {i} countWeight", 1))
            elif key == "tri":
                row = tuple(tk.integer(f"tri {i} vertex {k}", 0) for k in range(3))
            else:
                row = (tk.integer(f"weight {i} joint", 0, nj - 1), tk.number(f"weight {i} bias"), tk.vector(3, f"weight {i} position"))
            rows[key][i] = row
            lines[key][i] = line
        else:
            raise tk.error(f"mesh {m}: unexpected {key!r}", line)
    for key, ck in count_key.items():
        if ck not in counts:
            raise tk.error(f"mesh {m}: missing {ck}")
        if len(rows[key]) != counts[ck]:
            missing = min(set(range(counts[ck])) - set(rows[key]))
            raise tk.error(f"mesh {m}: {ck} is {counts[ck]} but {key} {missing} is missing")
    nv, nw = counts["numverts"], counts["numweights"]
    verts = [rows["vert"][i] for i in range(nv)]
    for i, (_, start, count) in enumerate(verts):
        if start + count > nw:
            raise tk.error(f"mesh {m}: vert {i} uses weights {start}..{start + count - 1} but numweights is {nw}", lines["vert"][i])
    tris = np.asarray([rows["tri"][i] for i in range(counts["numtris"])], dtype=np.int64).reshape(-1, 3)
    if tris.size and tris.max() >= nv:
        bad = int(np.argwhere(tris >= nv)[0, 0])
        raise tk.error(f"mesh {m}: tri {bad} uses vertex {int(tris[bad].max())} but numverts is {nv}", lines["tri"][bad])
    weights = [rows["weight"][i] for i in range(nw)]
    return MD5Mesh(
        shader=shader,
        uvs=np.asarray([v[0] for v in verts], dtype=np.float64).reshape(-1, 2),
        weight_start=np.asarray([v[1] for v in verts], dtype=np.int64),
        weight_count=np.asarray([v[2] for v in verts], dtype=np.int64),
        triangles=tris,
        weight_joint=np.asarray([w[0] for w in weights], dtype=np.int64),
        weight_bias=np.asarray([w[1] for w in weights], dtype=np.float64),
        weight_position=np.asarray([w[2] for w in weights], dtype=np.float64).reshape(-1, 3),
    )


def read_md5anim(path) -> MD5Anim:
    """Parse an ``.md5anim`` file.

    Raises
    ------
    MD5Error
        Naming the file and the line of the first problem (a frame with too few components, a flag
        pointing past ``numAnimatedComponents``, a missing frame, ...).
    """
    tk = _Tokens(Path(path))
    head = tk.header(["numFrames", "numJoints", "frameRate", "numAnimatedComponents"])
    nf, nj, nc = int(head["numFrames"]), int(head["numJoints"]), int(head["numAnimatedComponents"])
    rate = float(head["frameRate"])
    if not rate > 0:
        raise tk.error(f"frameRate is {rate}; it must be positive")
    if nf == 0 or nj == 0:
        raise tk.error("numFrames and numJoints must be at least 1")
    tk.expect("hierarchy")
    tk.expect("{")
    names, parents, flags, start, hlines = [], [], [], [], []
    for j in range(nj):
        if tk.peek() == "}":
            raise tk.error(f"the hierarchy block has {j} joints but numJoints is {nj}")
        line = tk.line
        names.append(tk.string(f"joint {j} name"))
        parents.append(tk.integer(f"joint {j} parent", -1, j - 1))
        f = tk.integer(f"joint {j} flags", 0, 63)
        s = tk.integer(f"joint {j} startIndex", 0)
        if s + bin(f).count("1") > nc:
            raise tk.error(f"joint {j}: flags {f} from startIndex {s} read past numAnimatedComponents {nc}", line)
        flags.append(f)
        start.append(s)
        hlines.append(line)
    tk.expect("}")
    bounds = np.zeros((nf, 2, 3))
    base_p, base_q = np.zeros((nj, 3)), np.zeros((nj, 3))
    frames = np.full((nf, nc), np.nan)
    have = np.zeros(nf, dtype=bool)
    while tk.peek() is not None:
        key = tk.next("a block")
        line = tk.toks[tk.i - 1][1]
        if key == "bounds":
            tk.expect("{")
            for f in range(nf):
                bounds[f, 0] = tk.vector(3, f"bounds {f} min")
                bounds[f, 1] = tk.vector(3, f"bounds {f} max")
            tk.expect("}")
        elif key == "baseframe":
            tk.expect("{")
            for j in range(nj):
                base_p[j] = tk.vector(3, f"baseframe joint {j} position")
                base_q[j] = tk.vector(3, f"baseframe joint {j} orientation")
            tk.expect("}")
        elif key == "frame":
            f = tk.integer("frame index", 0, nf - 1)
            if have[f]:
                raise tk.error(f"frame {f} is given twice", line)
            tk.expect("{")
            for c in range(nc):
                if tk.peek() == "}":
                    raise tk.error(f"frame {f} has {c} components but numAnimatedComponents is {nc}")
                frames[f, c] = tk.number(f"frame {f} component {c}")
            tk.expect("}")
            have[f] = True
        else:
            raise tk.error(f"unexpected {key!r}; expected bounds, baseframe or frame", line)
    if not have.all():
        raise tk.error(f"frame {int(np.flatnonzero(~have)[0])} is missing (numFrames is {nf})")
    return MD5Anim(
        path=tk.path, frame_rate=rate, names=names, parents=np.asarray(parents, dtype=np.int64),
        flags=np.asarray(flags, dtype=np.int64), start=np.asarray(start, dtype=np.int64),
        base_positions=base_p, base_orientations=base_q, frames=frames, bounds=bounds, hierarchy_lines=hlines,
    )


def md5_frame_local(anim: MD5Anim) -> tuple[np.ndarray, np.ndarray]:
    r"""Parent-relative joint transforms of every frame: the base frame with the flagged components replaced.

    Returns
    -------
    translation : (F, n, 3) float
    rotation : (F, n, 4) float
        Unit quaternions ``(w, x, y, z)``, w recovered by :func:`md5_quaternion`.
    """
    nf, nj = anim.frames.shape[0], len(anim.names)
    comp = np.broadcast_to(np.concatenate([anim.base_positions, anim.base_orientations], axis=1), (nf, nj, 6)).copy()
    for j in range(nj):
        k = anim.start[j]
        for bit in range(6):
            if anim.flags[j] & (1 << bit):
                comp[:, j, bit] = anim.frames[:, k]
                k += 1
    return comp[..., :3], md5_quaternion(comp[..., 3:])


def md5_model_joints(parents, translation, rotation) -> tuple[np.ndarray, np.ndarray]:
    r"""Model-space joints from parent-relative ones, the way Doom 3 does it, with quaternions:

    .. math:: p_n = p_{parent} + R_{parent}\, t_n, \qquad q_n = q_{parent}\, r_n

    Parameters
    ----------
    parents : (n,) int
    translation : (..., n, 3) float
    rotation : (..., n, 4) float, (w, x, y, z)

    Returns
    -------
    positions : (..., n, 3) float
    orientations : (..., n, 4) float
    """
    p = np.array(translation, dtype=np.float64)
    q = np.array(rotation, dtype=np.float64)
    for j, par in enumerate(parents):
        if par >= 0:
            p[..., j, :] = p[..., par, :] + quat_rotate(q[..., par, :], p[..., j, :])
            q[..., j, :] = quat_multiply(q[..., par, :], q[..., j, :])
            q[..., j, :] /= np.linalg.norm(q[..., j, :], axis=-1, keepdims=True)
    return p, q


def md5_positions(mesh: MD5Mesh, positions, orientations) -> np.ndarray:
    r"""Vertex positions the MD5 way, from model-space joints:

    .. math:: v = \sum_i b_i \left(p_{j_i} + R_{j_i}\, w_i\right)

    Parameters
    ----------
    mesh : MD5Mesh
    positions : (n, 3) float
        Model-space joint positions (the bind pose from the ``.md5mesh``, or a frame's).
    orientations : (n, 4) float

    Returns
    -------
    vertices : (v, 3) float
    """
    j = mesh.weight_joint
    per_weight = mesh.weight_bias[:, None] * (positions[j] + quat_rotate(orientations[j], mesh.weight_position))
    # Vertex i owns weights start..start+count-1: a cumulative sum gives every range's total at once.
    csum = np.concatenate([np.zeros((1, 3)), np.cumsum(per_weight, axis=0)])
    return csum[mesh.weight_start + mesh.weight_count] - csum[mesh.weight_start]


def md5_weight_spread(mesh_file: MD5MeshFile) -> float:
    r"""Largest distance, over all weights, between a weight's own position :math:`w_i` and
    :math:`B_{j_i} v` (the bind vertex seen from the weight's joint).

    0 when the file's weights are what one bind position and bind pose matrices express (as every
    exporter that starts from a single mesh writes); larger values are per-influence positions that
    linear blend skinning with one bind position cannot reproduce.
    """
    spread = 0.0
    for mesh in mesh_file.meshes:
        v = md5_positions(mesh, mesh_file.positions, mesh_file.orientations)
        owner = np.repeat(np.arange(len(v)), mesh.weight_count)
        widx = np.concatenate([np.arange(s, s + c) for s, c in zip(mesh.weight_start, mesh.weight_count)]) if len(v) else np.zeros(0, int)
        j = mesh.weight_joint[widx]
        local = quat_rotate(quat_conjugate(mesh_file.orientations[j]), v[owner] - mesh_file.positions[j])
        if len(local):
            spread = max(spread, float(np.linalg.norm(local - mesh.weight_position[widx], axis=1).max()))
    return spread


def vertex_normals(vertices, faces) -> np.ndarray:
    r"""Unit vertex normals: the area-weighted sum of the normals of the triangles around each vertex,

    .. math:: n_v = \operatorname{normalize}\Big(\sum_{f \ni v} (b_f - a_f) \times (c_f - a_f)\Big)

    (the cross product's length is twice the triangle's area, so large triangles count more).
    Triangles are counter-clockwise seen from the front. A vertex in no triangle gets ``(0, 0, 1)``.

    Parameters
    ----------
    vertices : (v, 3) float
    faces : (f, 3) int

    Returns
    -------
    normals : (v, 3) float
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    fn = np.cross(b - a, c - a)
    n = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(n, faces[:, i], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 1e-300, n / np.where(length > 1e-300, length, 1.0), [0.0, 0.0, 1.0])


def _check_same_skeleton(mf: MD5MeshFile, anim: MD5Anim) -> None:
    label = anim.path.name
    if len(anim.names) != len(mf.names):
        raise MD5Error(f"{label}: line {anim.hierarchy_lines[0] if anim.hierarchy_lines else 1}: "
                       f"{len(anim.names)} joints but {mf.path.name} has {len(mf.names)}")
    for j, (a, b, pa, pb) in enumerate(zip(anim.names, mf.names, anim.parents, mf.parents)):
        if a != b or pa != pb:
            raise MD5Error(
                f"{label}: line {anim.hierarchy_lines[j]}: joint {j} is {a!r} (parent {pa}) but in {mf.path.name} "
                f"it is {b!r} (parent {pb}); the animation is for another skeleton"
            )


def load_md5(mesh_path, anim_paths=()) -> SkinnedAsset:
    r"""Read an ``.md5mesh`` and any number of ``.md5anim`` files into a :class:`~coursekit.assets.SkinnedAsset`.

    Parameters
    ----------
    mesh_path : str or os.PathLike
    anim_paths : sequence of str or os.PathLike, or one path
        Each becomes a clip named after the file (``Walk.md5anim`` -> ``"Walk"``).

    Returns
    -------
    SkinnedAsset
        One skin over all joints with :math:`B_n = ({}^{model}T_{n,\,bind})^{-1}`, one primitive per
        mesh block (node 0), base pose :math:`{}^{parent}T_n = ({}^{model}T_{parent})^{-1}\,{}^{model}T_n`,
        clips with LINEAR keys at :math:`f / \text{frameRate}`.

    Raises
    ------
    MD5Error
        If a file is malformed (naming the file and the line), a vertex's biases sum to 0 or less, or an
        animation's hierarchy differs from the mesh's.
    """
    mf = read_md5mesh(mesh_path)
    if isinstance(anim_paths, (str, Path)):
        anim_paths = [anim_paths]
    n = len(mf.names)
    hierarchy = Hierarchy(mf.names, mf.parents)
    P, Q = mf.positions, mf.orientations
    # Base pose: each joint's bind transform relative to its parent's.
    t, r = P.copy(), Q.copy()
    child = mf.parents >= 0
    par = mf.parents[child]
    qp_inv = quat_conjugate(Q[par])
    t[child] = quat_rotate(qp_inv, P[child] - P[par])
    r[child] = quat_multiply(qp_inv, Q[child])
    base_pose = Pose(t, r)
    B = rigid_inverse(trs_to_matrix(P, Q))
    skin = Skin(name="md5", joints=np.arange(n), inverse_bind_matrices=B)
    label = mf.path.name
    primitives = []
    for m_i, mesh in enumerate(mf.meshes):
        v = md5_positions(mesh, P, Q)
        nv = len(v)
        k = int(mesh.weight_count.max()) if nv else 1
        slot = np.arange(k)
        used = slot[None, :] < mesh.weight_count[:, None]
        widx = np.where(used, mesh.weight_start[:, None] + slot[None, :], 0)
        joints = np.where(used, mesh.weight_joint[widx] if mesh.weight_joint.size else 0, 0)
        weights = np.where(used, mesh.weight_bias[widx] if mesh.weight_bias.size else 0.0, 0.0)
        total = weights.sum(axis=1)
        if nv and (np.any(total <= 0) or np.any(weights < 0)):
            bad = int(np.flatnonzero((total <= 0) | np.any(weights < 0, axis=1))[0])
            raise MD5Error(f"{label}: mesh {m_i} vert {bad}: weight biases are negative or sum to {total[bad]:g}; they must be positive")
        faces = mesh.triangles[:, ::-1].copy()  # MD5 lists triangles clockwise: make them counter-clockwise
        primitives.append(Primitive(
            name=mesh.shader or f"mesh_{m_i}", node=0, skin=0, positions=v, faces=faces,
            joints=joints.astype(np.int64), weights=weights / total[:, None], normals=vertex_normals(v, faces),
            uvs=mesh.uvs.copy(),
        ))
    clips = []
    for ap in anim_paths:
        anim = read_md5anim(ap)
        _check_same_skeleton(mf, anim)
        lt, lr = md5_frame_local(anim)
        times = np.arange(anim.frame_count) / anim.frame_rate
        tracks = []
        for j in range(n):
            tracks.append(Track(node=j, path="translation", times=times.copy(), values=lt[:, j].copy(), interpolation="LINEAR"))
            tracks.append(Track(node=j, path="rotation", times=times.copy(), values=lr[:, j].copy(), interpolation="LINEAR"))
        clips.append(Clip(name=anim.name, tracks=tracks, duration=float(times[-1])))
    return SkinnedAsset(
        name=mf.path.stem, hierarchy=hierarchy, base_pose=base_pose, skins=[skin],
        primitives=primitives, animations=clips, attribution="", source=str(mf.path),
    )
