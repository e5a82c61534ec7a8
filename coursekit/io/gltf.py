r"""Read glTF 2.0 skinned characters (``.gltf`` with embedded or external buffers, and ``.glb``).

The JSON document is decoded into pygltflib's object model (its dataclasses, built directly: its
``from_dict`` takes 1.5 s on the robot). coursekit checks the GLB framing itself (pygltflib's own reader
fails with a bare ``struct.error`` on a truncated file), decodes the buffers, and reads every accessor
with bounds checks, so that a malformed file raises :class:`~coursekit.errors.GLTFError` naming the
file and the item, never an ``IndexError``.

What is read, into a :class:`~coursekit.assets.SkinnedAsset`:

- every node of the file, reordered parents before children (a stable topological order: a file that
  already lists parents first keeps its node indices), names made unique (``node_12`` for an unnamed
  node 12, ``name_12`` for a duplicate);
- the base pose from each node's TRS or ``matrix`` (decomposed into TRS; a sheared matrix is an error);
- skins: joints and inverse bind matrices :math:`B_j` (identity where the file gives none);
- every triangle primitive of every mesh node, ordered by the node's hierarchy index then primitive
  index: positions, faces (strips and fans are triangulated), ``JOINTS_n`` / ``WEIGHTS_n`` (all sets,
  so k = 8 with ``_1``), normals and ``TEXCOORD_0``; any component type, normalized integers, sparse
  accessors, interleaved buffer views. A mesh node without a skin is bound rigidly to its own node (a
  one-joint skin with an identity inverse bind matrix), so that it moves with that node;
- animation channels on translation, rotation and scale with LINEAR, STEP and CUBICSPLINE samplers;
  rotations converted from glTF's ``(x, y, z, w)`` to ``(w, x, y, z)`` and normalized.

Per the glTF spec the skinned mesh node's own transform is ignored: for joint j of a skin, the joint
matrix is :math:`S_j = K_{joint_j}\,B_j`, the joint's global transform times its inverse bind matrix.
Morph targets, materials, textures, cameras and lights are not read.
"""

from __future__ import annotations

import base64
import binascii
import json
import struct
import urllib.parse
from pathlib import Path

import numpy as np

from ..assets import Clip, Primitive, Skin, SkinnedAsset, Track
from ..errors import CourseKitError, GLTFError
from ..hierarchy import Hierarchy, Pose
from ..transforms import matrix_to_trs, trs_to_matrix

__all__ = ["load_gltf", "SUPPORTED_EXTENSIONS"]

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942

#: Required extensions that coursekit can honour: they change only what coursekit does not read
#: (materials, textures, lights), or only widen accessor component types, which are all read anyway.
SUPPORTED_EXTENSIONS = frozenset(
    {
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "KHR_texture_basisu",
        "EXT_texture_webp",
        "EXT_texture_avif",
        "KHR_lights_punctual",
        "KHR_materials_unlit",
        "KHR_materials_emissive_strength",
        "KHR_materials_ior",
        "KHR_materials_specular",
        "KHR_materials_transmission",
        "KHR_materials_volume",
        "KHR_materials_clearcoat",
        "KHR_materials_sheen",
        "KHR_materials_iridescence",
        "KHR_materials_anisotropy",
        "KHR_materials_dispersion",
        "KHR_materials_variants",
        "KHR_materials_pbrSpecularGlossiness",
    }
)

_COMPONENT = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
_COMPONENT_NAME = {5120: "BYTE", 5121: "UNSIGNED_BYTE", 5122: "SHORT", 5123: "UNSIGNED_SHORT", 5125: "UNSIGNED_INT", 5126: "FLOAT"}
# type -> (columns, rows): a vector is one column; matrices are column major.
_TYPE = {"SCALAR": (1, 1), "VEC2": (1, 2), "VEC3": (1, 3), "VEC4": (1, 4), "MAT2": (2, 2), "MAT3": (3, 3), "MAT4": (4, 4)}
_MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES", 5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
# An accessor without a buffer view (all zeros, or sparse only) allocates its count: bound it, so that a
# corrupt count gives an error instead of exhausting memory.
_MAX_UNBACKED_ELEMENTS = 1 << 24


def _make(cls, d):
    """A pygltflib object from a JSON object (unknown keys dropped); anything else is returned as is
    and rejected where it is used."""
    if not isinstance(d, dict):
        return d
    import dataclasses

    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in d.items() if k in names})


def _document(raw: dict):
    """pygltflib's object model of a glTF JSON document.

    Built directly with the dataclass constructors: pygltflib's own ``from_dict`` (dataclasses_json)
    takes 1.5 s on the robot's 1,800 animation samplers, this takes milliseconds. Primitive attributes
    stay a dict, so that every ``JOINTS_n`` / ``WEIGHTS_n`` set is seen.
    """
    import pygltflib as g

    def many(key, cls, fix=None):
        value = raw.get(key)
        if not isinstance(value, list):
            return value if value is not None else []
        out = [_make(cls, d) for d in value]
        if fix is not None:
            for o in out:
                if isinstance(o, cls):
                    fix(o)
        return out

    def fix_accessor(a):
        if isinstance(a.sparse, dict):
            a.sparse = _make(g.Sparse, a.sparse)
            if isinstance(a.sparse, g.Sparse):
                a.sparse.indices = _make(g.AccessorSparseIndices, a.sparse.indices)
                a.sparse.values = _make(g.AccessorSparseValues, a.sparse.values)

    def fix_mesh(m):
        if isinstance(m.primitives, list):
            m.primitives = [_make(g.Primitive, p) for p in m.primitives]

    def fix_animation(a):
        if isinstance(a.samplers, list):
            a.samplers = [_make(g.AnimationSampler, s) for s in a.samplers]
        if isinstance(a.channels, list):
            a.channels = [_make(g.AnimationChannel, c) for c in a.channels]
            for c in a.channels:
                if isinstance(c, g.AnimationChannel):
                    c.target = _make(g.AnimationChannelTarget, c.target)

    doc = g.GLTF2()
    doc.asset = _make(g.Asset, raw.get("asset"))
    doc.nodes = many("nodes", g.Node)
    doc.skins = many("skins", g.Skin)
    doc.meshes = many("meshes", g.Mesh, fix_mesh)
    doc.accessors = many("accessors", g.Accessor, fix_accessor)
    doc.bufferViews = many("bufferViews", g.BufferView)
    doc.buffers = many("buffers", g.Buffer)
    doc.animations = many("animations", g.Animation, fix_animation)
    doc.scenes = many("scenes", g.Scene)
    return doc


def _is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


class _Reader:
    """One file being read: the document, its buffers, and the file name for messages."""

    def __init__(self, path: Path):
        self.path = path
        self.label = path.name
        self.doc = None
        self.buffers: list[bytes | None] = []
        self._accessor_cache: dict[int, np.ndarray] = {}

    # -- errors and checked field access -----------------------------------------------------------

    def error(self, msg: str) -> GLTFError:
        return GLTFError(f"{self.label}: {msg}")

    def index(self, value, count: int, what: str, of: str) -> int:
        """``value`` as an index into a list of ``count`` items called ``of``."""
        if not _is_int(value):
            raise self.error(f"{what} is {value!r}, not an index into {of}")
        if not 0 <= value < count:
            raise self.error(f"{what} is {value}, out of range: the file has {count} {of}")
        return int(value)

    def nonneg_int(self, value, what: str, default: int | None = None) -> int:
        if value is None and default is not None:
            return default
        if not _is_int(value) or value < 0:
            raise self.error(f"{what} is {value!r}, not a non-negative integer")
        return int(value)

    def items(self, name: str) -> list:
        value = getattr(self.doc, name, None)
        if value is None:
            return []
        if not isinstance(value, list):
            raise self.error(f"'{name}' is {type(value).__name__}, not a list")
        return value

    def item(self, name: str, i: int, cls):
        """``doc.<name>[i]``, checked to be a decoded pygltflib object."""
        obj = self.items(name)[i]
        if not isinstance(obj, cls):
            raise self.error(f"{name[:-1]} {i} is not a JSON object")
        return obj

    def floats(self, value, n: int, what: str) -> np.ndarray:
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise self.error(f"{what} is {value!r}, not {n} numbers") from None
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise self.error(f"{what} is {value!r}, not {n} finite numbers")
        return a

    # -- the container -----------------------------------------------------------------------------

    def read(self) -> None:
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            raise GLTFError(f"{self.path}: no such file") from None
        except OSError as e:
            raise GLTFError(f"{self.path}: cannot read ({e.strerror or e})") from None
        bin_chunk = None
        if data[:4] == GLB_MAGIC:
            text, bin_chunk = self._glb_chunks(data)
        elif self.path.suffix.lower() == ".glb":
            raise self.error(f"bad magic {data[:4]!r}: a .glb file starts with b'glTF'")
        else:
            try:
                text = data.decode("utf-8-sig")
            except UnicodeDecodeError as e:
                raise self.error(f"not UTF-8 JSON (byte {e.start}); a binary glTF must start with b'glTF'") from None
        self._parse_json(text)
        self._load_buffers(bin_chunk)

    def _glb_chunks(self, data: bytes) -> tuple[str, bytes | None]:
        if len(data) < 12:
            raise self.error(f"truncated GLB header: {len(data)} bytes, need 12")
        _, version, length = struct.unpack_from("<4sII", data, 0)
        if version != 2:
            raise self.error(f"GLB version {version}; only glTF 2.0 (version 2) is supported")
        if length > len(data):
            raise self.error(f"truncated: the GLB header declares {length} bytes but the file has {len(data)}")
        offset, chunks = 12, []
        while offset < length:
            if offset + 8 > length:
                raise self.error(f"truncated chunk header at byte {offset} (file length {length})")
            clen, ctype = struct.unpack_from("<II", data, offset)
            start, end = offset + 8, offset + 8 + clen
            if end > length:
                raise self.error(
                    f"truncated chunk {len(chunks)}: declares {clen} bytes at byte {start}, past the end of the file ({length} bytes)"
                )
            chunks.append((ctype, data[start:end]))
            offset = end + (-end % 4)  # chunks start 4-byte aligned
        if not chunks or chunks[0][0] != CHUNK_JSON:
            raise self.error("the first GLB chunk must be the JSON chunk")
        try:
            text = chunks[0][1].decode("utf-8").rstrip(" \x00")
        except UnicodeDecodeError as e:
            raise self.error(f"JSON chunk is not UTF-8 (byte {e.start})") from None
        bins = [c for t, c in chunks[1:] if t == CHUNK_BIN]
        return text, (bins[0] if bins else None)

    def _parse_json(self, text: str) -> None:
        try:
            raw = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as e:
            raise self.error(f"invalid JSON: {e}") from None
        if not isinstance(raw, dict):
            raise self.error("the JSON document is not an object")
        asset = raw.get("asset")
        version = asset.get("version") if isinstance(asset, dict) else None
        if not isinstance(version, str) or not version.startswith("2."):
            raise self.error(f"asset.version is {version!r}; only glTF 2.0 is supported")
        required = raw.get("extensionsRequired") or []
        if not isinstance(required, list):
            raise self.error("extensionsRequired is not a list")
        for ext in required:
            if not isinstance(ext, str) or ext not in SUPPORTED_EXTENSIONS:
                raise self.error(
                    f"requires extension {ext!r}, which coursekit does not support "
                    f"(supported: {', '.join(sorted(SUPPORTED_EXTENSIONS))})"
                )
        self.doc = _document(raw)

    def _load_buffers(self, bin_chunk: bytes | None) -> None:
        import pygltflib

        for i, buf in enumerate(self.items("buffers")):
            if not isinstance(buf, pygltflib.Buffer):
                raise self.error(f"buffer {i} is not a JSON object")
            declared = self.nonneg_int(buf.byteLength, f"buffer {i} byteLength")
            uri = buf.uri
            if uri is None:
                if i != 0 or bin_chunk is None:
                    raise self.error(f"buffer {i} has no uri and there is no GLB binary chunk for it")
                data = bin_chunk
            elif not isinstance(uri, str):
                raise self.error(f"buffer {i}: uri is {uri!r}, not a string")
            elif uri.startswith("data:"):
                head, _, payload = uri.partition(",")
                if not head.endswith(";base64"):
                    raise self.error(f"buffer {i}: data URI is not base64 encoded ({head[:40]!r})")
                try:
                    data = base64.b64decode(payload, validate=True)
                except (binascii.Error, ValueError) as e:
                    raise self.error(f"buffer {i}: data URI is not valid base64 ({e})") from None
            else:
                parsed = urllib.parse.urlparse(uri)
                if parsed.scheme and len(parsed.scheme) > 1:  # a one-letter scheme is a Windows drive
                    raise self.error(f"buffer {i}: uri {uri!r} is not a relative file path; download it first")
                file = self.path.parent / urllib.parse.unquote(uri)
                try:
                    data = file.read_bytes()
                except OSError:
                    raise self.error(
                        f"buffer {i}: missing buffer file {uri!r} (looked for {file}); keep it next to the .gltf"
                    ) from None
            if len(data) < declared:
                raise self.error(f"buffer {i} declares {declared} bytes but its data has only {len(data)}")
            self.buffers.append(data[:declared] if declared else data)

    # -- accessors ---------------------------------------------------------------------------------

    def view_bytes(self, bv_index: int, what: str) -> tuple[bytes, int, int, int | None]:
        """(buffer data, view start, view length, byteStride) of a checked buffer view."""
        import pygltflib

        bv = self.item("bufferViews", bv_index, pygltflib.BufferView)
        b = self.index(bv.buffer, len(self.buffers), f"bufferView {bv_index} buffer", "buffers")
        start = self.nonneg_int(bv.byteOffset, f"bufferView {bv_index} byteOffset", 0)
        length = self.nonneg_int(bv.byteLength, f"bufferView {bv_index} byteLength")
        data = self.buffers[b]
        if start + length > len(data):
            raise self.error(
                f"{what}bufferView {bv_index} spans bytes {start}..{start + length} past the end of buffer {b} ({len(data)} bytes)"
            )
        stride = bv.byteStride
        if stride is not None:
            stride = self.nonneg_int(stride, f"bufferView {bv_index} byteStride")
        return data, start, length, stride

    def accessor(self, a_index, what: str) -> np.ndarray:
        """Accessor ``a_index`` as float64 (normalized integers scaled) or its integer dtype.

        Returns ``(count, n)`` for vectors and scalars (n = 1), ``(count, rows, cols)`` for matrices.
        """
        import pygltflib

        i = self.index(a_index, len(self.items("accessors")), what, "accessors")
        if i in self._accessor_cache:
            return self._accessor_cache[i]
        acc = self.item("accessors", i, pygltflib.Accessor)
        name = f"accessor {i}"
        if not _is_int(acc.componentType) or acc.componentType not in _COMPONENT:
            raise self.error(f"{name}: componentType {acc.componentType!r} is not one of {sorted(_COMPONENT)}")
        if not isinstance(acc.type, str) or acc.type not in _TYPE:
            raise self.error(f"{name}: type {acc.type!r} is not one of {', '.join(_TYPE)}")
        dtype = _COMPONENT[acc.componentType]
        cols, rows = _TYPE[acc.type]
        count = self.nonneg_int(acc.count, f"{name} count")
        csize = dtype.itemsize
        # Matrix columns start on 4-byte boundaries (matters for byte and short matrices).
        col_bytes = rows * csize if cols == 1 else -(-rows * csize // 4) * 4
        elem = cols * col_bytes
        if acc.bufferView is None:
            if count * cols * rows > _MAX_UNBACKED_ELEMENTS:
                raise self.error(f"{name}: count {count} without a bufferView is implausibly large")
            out = np.zeros((count, cols, rows), dtype=dtype)
        else:
            bv = self.index(acc.bufferView, len(self.items("bufferViews")), f"{name} bufferView", "bufferViews")
            data, vstart, vlen, stride = self.view_bytes(bv, f"{name}: ")
            stride = stride or elem
            if stride < elem:
                raise self.error(f"{name} (bufferView {bv}): byteStride {stride} is less than the element size {elem}")
            off = self.nonneg_int(acc.byteOffset, f"{name} byteOffset", 0)
            need = off + (stride * (count - 1) + elem if count else 0)
            if need > vlen:
                raise self.error(
                    f"{name} (bufferView {bv}) reads bytes {vstart + off}..{vstart + need} past the end of the "
                    f"buffer view ({vstart}..{vstart + vlen}); the accessor or view is truncated"
                )
            out = np.ndarray(
                (count, cols, rows), dtype=dtype, buffer=data, offset=vstart + off, strides=(stride, col_bytes, csize)
            ).copy()
        if acc.sparse is not None:
            self._apply_sparse(acc.sparse, out, name, dtype, cols, rows)
        if acc.normalized:
            if dtype.kind == "f" or acc.componentType == 5125:
                raise self.error(f"{name}: normalized is only allowed for byte and short components")
            info = np.iinfo(dtype)
            res = np.maximum(out.astype(np.float64) / info.max, -1.0)
        elif dtype.kind == "f":
            res = out.astype(np.float64)
            if not np.all(np.isfinite(res)):
                bad = int(np.argwhere(~np.isfinite(res))[0, 0])
                raise self.error(f"{name}: element {bad} is NaN or infinite")
        else:
            res = out.astype(np.int64)
        # (count, cols, rows) holds column-major data: transpose matrices to (count, rows, cols).
        res = res[:, 0, :] if cols == 1 else np.swapaxes(res, 1, 2)
        res.setflags(write=False)
        self._accessor_cache[i] = res
        return res

    def _apply_sparse(self, sparse, out: np.ndarray, name: str, dtype, cols: int, rows: int) -> None:
        import pygltflib

        if not isinstance(sparse, pygltflib.Sparse):
            raise self.error(f"{name}: sparse is not a JSON object")
        n = self.nonneg_int(sparse.count, f"{name} sparse.count")
        ind, val = sparse.indices, sparse.values
        if not isinstance(ind, pygltflib.AccessorSparseIndices) or not isinstance(val, pygltflib.AccessorSparseValues):
            raise self.error(f"{name}: sparse needs 'indices' and 'values' objects")
        if ind.componentType not in (5121, 5123, 5125):
            raise self.error(f"{name}: sparse.indices componentType {ind.componentType!r} is not an unsigned integer type")
        idt = _COMPONENT[ind.componentType]
        nv = len(self.items("bufferViews"))
        bvi = self.index(ind.bufferView, nv, f"{name} sparse.indices.bufferView", "bufferViews")
        data, vstart, vlen, _ = self.view_bytes(bvi, f"{name} sparse indices: ")
        off = self.nonneg_int(ind.byteOffset, f"{name} sparse.indices.byteOffset", 0)
        if off + n * idt.itemsize > vlen:
            raise self.error(f"{name}: sparse indices (bufferView {bvi}) read past the end of the view ({vlen} bytes)")
        idx = np.frombuffer(data, dtype=idt, count=n, offset=vstart + off).astype(np.int64)
        if n and (idx.max() >= out.shape[0]):
            raise self.error(f"{name}: sparse index {int(idx.max())} is out of range for count {out.shape[0]}")
        bvv = self.index(val.bufferView, nv, f"{name} sparse.values.bufferView", "bufferViews")
        data, vstart, vlen, _ = self.view_bytes(bvv, f"{name} sparse values: ")
        off = self.nonneg_int(val.byteOffset, f"{name} sparse.values.byteOffset", 0)
        col_bytes = rows * dtype.itemsize if cols == 1 else -(-rows * dtype.itemsize // 4) * 4
        elem = cols * col_bytes
        if off + n * elem > vlen:
            raise self.error(f"{name}: sparse values (bufferView {bvv}) read past the end of the view ({vlen} bytes)")
        values = np.ndarray((n, cols, rows), dtype=dtype, buffer=data, offset=vstart + off, strides=(elem, col_bytes, dtype.itemsize))
        out[idx] = values


# ---------------------------------------------------------------------------------------------------
# nodes
# ---------------------------------------------------------------------------------------------------


def _node_order(r: _Reader) -> tuple[np.ndarray, np.ndarray]:
    """(order, parents): order[new] = old index, parents in old indices; checks the graph is a forest."""
    import heapq

    import pygltflib

    nodes = r.items("nodes")
    n = len(nodes)
    parent = np.full(n, -1, dtype=np.int64)
    children: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        node = r.item("nodes", i, pygltflib.Node)
        kids = node.children or []
        if not isinstance(kids, list):
            raise r.error(f"node {i} children is {kids!r}, not a list")
        for c in kids:
            c = r.index(c, n, f"node {i} child", "nodes")
            if c == i:
                raise r.error(f"node {i} lists itself as a child: the node graph has a cycle")
            if parent[c] >= 0:
                if parent[c] == i:
                    raise r.error(f"node {i} lists child {c} twice")
                raise r.error(f"node {c} is a child of both node {parent[c]} and node {i}; glTF nodes have one parent")
            parent[c] = i
            children[i].append(c)
    # Stable topological order: always take the smallest available index, so a file that lists
    # parents before children keeps its indices.
    heap = [i for i in range(n) if parent[i] < 0]
    heapq.heapify(heap)
    order = []
    while heap:
        i = heapq.heappop(heap)
        order.append(i)
        for c in children[i]:
            heapq.heappush(heap, c)
    if len(order) < n:
        seen = set(order)
        stuck = min(i for i in range(n) if i not in seen)
        cycle = [stuck]
        j = int(parent[stuck])
        while j not in cycle:
            cycle.append(j)
            j = int(parent[j])
        cycle = cycle[cycle.index(j):][::-1]  # parent -> child order
        m = cycle.index(min(cycle))
        cycle = cycle[m:] + cycle[:m] + [cycle[m]]
        raise r.error(f"the node graph has a cycle: {' -> '.join(f'node {k}' for k in cycle)}")
    return np.asarray(order, dtype=np.int64), parent


def _unique_names(r: _Reader, n: int) -> list[str]:
    names: list[str] = []
    used: set[str] = set()
    for i, node in enumerate(r.items("nodes")):
        base = node.name if isinstance(node.name, str) and node.name.strip() else None
        name = base if base is not None else f"node_{i}"
        if name in used:
            name = f"{base}_{i}" if base is not None else f"node_{i}"
            while name in used:
                name += "_"
        used.add(name)
        names.append(name)
    return names


def _base_pose(r: _Reader, order: np.ndarray) -> Pose:
    n = len(order)
    t = np.zeros((n, 3))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    s = np.ones((n, 3))
    for new, old in enumerate(order):
        node = r.items("nodes")[old]
        what = f"node {old}"
        if node.matrix is not None:
            m = r.floats(node.matrix, 16, f"{what} matrix").reshape(4, 4).T  # column major in the file
            if not np.allclose(m[3], [0, 0, 0, 1]):
                raise r.error(f"{what} matrix is not affine (last row {m[3].tolist()})")
            try:
                tt, qq, ss = matrix_to_trs(m)
            except CourseKitError as e:
                if "shear" in str(e):
                    raise r.error(f"{what} matrix has shear; coursekit poses are translation, rotation and scale only") from None
                raise r.error(f"{what} matrix cannot be decomposed into TRS: {e}") from None
            back = trs_to_matrix(tt, qq, ss)
            if not np.allclose(back, m, atol=1e-5 * max(1.0, float(np.abs(m).max()))):
                raise r.error(f"{what} matrix has shear; coursekit poses are translation, rotation and scale only")
            t[new], q[new], s[new] = tt, qq, ss
            continue
        if node.translation is not None:
            t[new] = r.floats(node.translation, 3, f"{what} translation")
        if node.rotation is not None:
            xyzw = r.floats(node.rotation, 4, f"{what} rotation")
            norm = np.linalg.norm(xyzw)
            if norm < 1e-12:
                raise r.error(f"{what} rotation {xyzw.tolist()} is zero; use [0, 0, 0, 1] for no rotation")
            q[new] = np.roll(xyzw, 1) / norm
        if node.scale is not None:
            s[new] = r.floats(node.scale, 3, f"{what} scale")
    return Pose(t, q, s)


# ---------------------------------------------------------------------------------------------------
# meshes and skins
# ---------------------------------------------------------------------------------------------------


def _skin(r: _Reader, k: int, new_index: np.ndarray) -> Skin:
    import pygltflib

    sk = r.item("skins", k, pygltflib.Skin)
    joints = sk.joints
    if not isinstance(joints, list) or not joints:
        raise r.error(f"skin {k} has no joints list")
    n = len(r.items("nodes"))
    old = [r.index(j, n, f"skin {k} joint {a}", "nodes") for a, j in enumerate(joints)]
    if len(set(old)) != len(old):
        raise r.error(f"skin {k} lists a joint node twice")
    if sk.inverseBindMatrices is None:
        ibm = np.tile(np.eye(4), (len(old), 1, 1))
    else:
        ibm = r.accessor(sk.inverseBindMatrices, f"skin {k} inverseBindMatrices")
        if ibm.ndim != 3 or ibm.shape[1:] != (4, 4) or ibm.dtype.kind != "f":
            raise r.error(f"skin {k} inverseBindMatrices (accessor {sk.inverseBindMatrices}) is not MAT4")
        if ibm.shape[0] < len(old):
            raise r.error(
                f"skin {k} has {len(old)} joints but inverseBindMatrices (accessor {sk.inverseBindMatrices}) holds {ibm.shape[0]}"
            )
        ibm = np.array(ibm[: len(old)])
    name = sk.name if isinstance(sk.name, str) and sk.name else f"skin_{k}"
    return Skin(name=name, joints=new_index[np.asarray(old)], inverse_bind_matrices=ibm)


def _faces(r: _Reader, prim, vcount: int, what: str) -> np.ndarray:
    mode = 4 if prim.mode is None else prim.mode
    if mode not in (4, 5, 6):
        raise r.error(f"{what}: mode {mode!r} ({_MODES.get(mode, 'unknown') if _is_int(mode) else 'unknown'}) is not a triangle mesh; only TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN can be skinned as surfaces")
    if prim.indices is None:
        idx = np.arange(vcount, dtype=np.int64)
    else:
        a = r.accessor(prim.indices, f"{what} indices")
        if a.ndim != 2 or a.shape[1] != 1 or a.dtype.kind not in "iu":
            raise r.error(f"{what}: indices (accessor {prim.indices}) are not unsigned integer scalars")
        idx = a[:, 0]
        if idx.size and (idx.min() < 0 or idx.max() >= vcount):
            raise r.error(f"{what}: index {int(idx.max())} is out of range for {vcount} vertices")
    if mode == 4:
        if idx.size % 3:
            raise r.error(f"{what}: {idx.size} triangle indices is not a multiple of 3")
        return idx.reshape(-1, 3)
    m = max(idx.size - 2, 0)
    i = np.arange(m)
    if mode == 5:  # strip: every other triangle flips winding (glTF 2.0 spec, section 3.7.2.1)
        return np.stack([idx[i], idx[i + 1 + i % 2], idx[i + 2 - i % 2]], axis=1) if m else np.zeros((0, 3), np.int64)
    return np.stack([idx[i + 1], idx[i + 2], np.full(m, idx[0] if idx.size else 0)], axis=1) if m else np.zeros((0, 3), np.int64)


def _attribute(attrs, key: str):
    return attrs.get(key) if isinstance(attrs, dict) else getattr(attrs, key, None)


def _primitive(r: _Reader, mesh_i: int, p_i: int, prim, node_new: int, skin_i: int, skin: Skin, name: str, rigid: bool) -> Primitive:
    import pygltflib

    what = f"mesh {mesh_i} primitive {p_i}"
    if not isinstance(prim, pygltflib.Primitive):
        raise r.error(f"{what} is not a JSON object")
    attrs = prim.attributes
    if attrs is None or isinstance(attrs, (list, str, int, float)):
        raise r.error(f"{what}: attributes is not an object")
    keys = set(attrs.keys()) if isinstance(attrs, dict) else set(vars(attrs))

    def read(key: str, width: int, kinds: str = "f"):
        acc = _attribute(attrs, key)
        if acc is None:
            return None
        a = r.accessor(acc, f"{what} {key}")
        if a.ndim != 2 or a.shape[1] != width or a.dtype.kind not in kinds:
            raise r.error(f"{what}: {key} (accessor {acc}) is not VEC{width} of the right component type")
        return a

    # KHR_mesh_quantization stores geometry as (normalized or plain) integers: read them as numbers.
    pos = read("POSITION", 3, "fiu")
    if pos is None:
        raise r.error(f"{what} has no POSITION attribute")
    v = pos.shape[0]

    def same_count(a, key):
        if a is not None and a.shape[0] != v:
            raise r.error(f"{what}: {key} has {a.shape[0]} elements but POSITION has {v}")
        return a

    normals = same_count(read("NORMAL", 3, "fiu"), "NORMAL")
    uvs = same_count(read("TEXCOORD_0", 2, "fiu"), "TEXCOORD_0")
    sets = 0
    while f"JOINTS_{sets}" in keys and _attribute(attrs, f"JOINTS_{sets}") is not None:
        sets += 1
    j_list, w_list = [], []
    for s in range(sets):
        j = same_count(read(f"JOINTS_{s}", 4, "iu"), f"JOINTS_{s}")
        w = same_count(read(f"WEIGHTS_{s}", 4, "f"), f"WEIGHTS_{s}")
        if w is None:
            raise r.error(f"{what} has JOINTS_{s} but no WEIGHTS_{s}")
        j_list.append(j)
        w_list.append(w)
    nj = len(skin.joints)
    if sets == 0:
        if rigid:
            joints = np.zeros((v, 1), dtype=np.int64)
            weights = np.ones((v, 1))
        else:
            raise r.error(f"{what} is on a skinned node but has no JOINTS_0 / WEIGHTS_0")
    else:
        joints = np.concatenate(j_list, axis=1).astype(np.int64)
        weights = np.concatenate(w_list, axis=1)
        if np.any(weights < 0):
            vert = int(np.argwhere(weights < 0)[0, 0])
            raise r.error(f"{what}: vertex {vert} has a negative weight")
        used = weights > 0
        bad = used & (joints >= nj)
        if np.any(bad):
            vert = int(np.argwhere(bad)[0, 0])
            raise r.error(f"{what}: vertex {vert} uses joint {int(joints[bad][0])} but skin {skin_i} has {nj} joints")
        # An unused slot may hold any index: point it at joint 0 so that indexing stays in range.
        joints = np.where(used, joints, 0)
        total = weights.sum(axis=1)
        if np.any(total <= 0):
            vert = int(np.flatnonzero(total <= 0)[0])
            raise r.error(f"{what}: vertex {vert} has weights that sum to 0; every vertex needs a joint")
        # The spec asks for sums of 1; float32 files miss by ~1e-7 and quantized ones by more: renormalize
        # (as three.js does), so that Primitive.weights rows sum to 1.
        weights = weights / total[:, None]
    if normals is not None:
        normals = np.array(normals, dtype=np.float64)
    if uvs is not None:
        uvs = np.array(uvs, dtype=np.float64)
    faces = _faces(r, prim, v, what)
    return Primitive(
        name=name, node=node_new, skin=skin_i, positions=np.array(pos, dtype=np.float64), faces=faces,
        joints=joints, weights=weights, normals=normals, uvs=uvs,
    )


# ---------------------------------------------------------------------------------------------------
# animations
# ---------------------------------------------------------------------------------------------------


def _clip(r: _Reader, a_i: int, anim, new_index: np.ndarray, used_names: set[str]) -> Clip:
    import pygltflib

    if not isinstance(anim, pygltflib.Animation):
        raise r.error(f"animation {a_i} is not a JSON object")
    samplers = anim.samplers if isinstance(anim.samplers, list) else []
    channels = anim.channels if isinstance(anim.channels, list) else []
    n_nodes = len(new_index)
    tracks: list[Track] = []
    for c_i, ch in enumerate(channels):
        what = f"animation {a_i} channel {c_i}"
        if not isinstance(ch, pygltflib.AnimationChannel) or not isinstance(ch.target, pygltflib.AnimationChannelTarget):
            raise r.error(f"{what} is not an object with a target")
        path = ch.target.path
        if path == "weights" or ch.target.node is None:
            continue  # morph target weights, or a target given by an extension: not read
        if path not in ("translation", "rotation", "scale"):
            raise r.error(f"{what}: target.path {path!r} is not translation, rotation, scale or weights")
        node = r.index(ch.target.node, n_nodes, f"{what} target.node", "nodes")
        s_i = r.index(ch.sampler, len(samplers), f"{what} sampler", f"samplers in animation {a_i}")
        smp = samplers[s_i]
        if not isinstance(smp, pygltflib.AnimationSampler):
            raise r.error(f"animation {a_i} sampler {s_i} is not a JSON object")
        interp = "LINEAR" if smp.interpolation is None else smp.interpolation
        if interp not in ("LINEAR", "STEP", "CUBICSPLINE"):
            raise r.error(f"animation {a_i} sampler {s_i}: interpolation {interp!r} is not LINEAR, STEP or CUBICSPLINE")
        times = r.accessor(smp.input, f"animation {a_i} sampler {s_i} input")
        if times.ndim != 2 or times.shape[1] != 1 or times.dtype.kind != "f":
            raise r.error(f"animation {a_i} sampler {s_i}: input (accessor {smp.input}) is not float scalars")
        times = np.array(times[:, 0])
        k = times.size
        if k == 0:
            raise r.error(f"animation {a_i} sampler {s_i}: input (accessor {smp.input}) has no keys")
        if np.any(np.diff(times) <= 0):
            at = int(np.flatnonzero(np.diff(times) <= 0)[0])
            raise r.error(
                f"animation {a_i} sampler {s_i}: key times must increase, but key {at + 1} ({times[at + 1]}) follows {times[at]}"
            )
        c = 4 if path == "rotation" else 3
        vals = r.accessor(smp.output, f"animation {a_i} sampler {s_i} output")
        if vals.ndim != 2 or vals.shape[1] != c or vals.dtype.kind != "f":
            raise r.error(f"animation {a_i} sampler {s_i}: output (accessor {smp.output}) is not VEC{c} for {path}")
        per_key = 3 if interp == "CUBICSPLINE" else 1
        if vals.shape[0] != per_key * k:
            raise r.error(
                f"animation {a_i} sampler {s_i}: {vals.shape[0]} output values for {k} keys; {interp} needs {per_key * k}"
            )
        vals = np.array(vals)
        if per_key == 3:
            vals = vals.reshape(k, 3, c)
        if path == "rotation":
            vals = np.roll(vals, 1, axis=-1)  # (x, y, z, w) -> (w, x, y, z)
            key = vals[:, 1] if per_key == 3 else vals
            norms = np.linalg.norm(key, axis=-1)
            if np.any(norms < 1e-12):
                raise r.error(f"animation {a_i} sampler {s_i}: rotation key {int(np.argmin(norms))} is zero")
            # SimpleSkin and other exporters write keys of length != 1; the tangents stay as they are.
            if per_key == 3:
                vals[:, 1] = key / norms[:, None]
            else:
                vals = key / norms[:, None]
        tracks.append(Track(node=int(new_index[node]), path=path, times=times, values=vals, interpolation=interp))
    name = anim.name if isinstance(anim.name, str) and anim.name else f"animation_{a_i}"
    if name in used_names:
        name = f"{name}_{a_i}"
    used_names.add(name)
    duration = float(max((t.times[-1] for t in tracks), default=0.0))
    return Clip(name=name, tracks=tracks, duration=duration)


# ---------------------------------------------------------------------------------------------------
# the reader
# ---------------------------------------------------------------------------------------------------


def load_gltf(path) -> SkinnedAsset:
    r"""Read a glTF 2.0 file (``.gltf`` or ``.glb``) into a :class:`~coursekit.assets.SkinnedAsset`.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.glb``, or a ``.gltf`` whose buffers are data URIs or files next to it.

    Returns
    -------
    SkinnedAsset
        Hierarchy (parents before children; a file already in that order keeps its node indices), base
        pose, skins with inverse bind matrices :math:`B_j`, the primitives of every mesh node ordered
        by node then primitive index, and one clip per animation (``animation_i`` where unnamed). The
        skinning matrices are :math:`S_j = K_{joint_j} B_j`; the mesh node's own transform is ignored.
        ``attribution`` is the file's ``asset.copyright`` if any.

    Raises
    ------
    GLTFError
        If the file is missing or malformed (bad magic, truncated chunk, an accessor past its buffer, a
        missing buffer, an unsupported required extension, a node cycle, ...), naming the file and the
        item.

    Examples
    --------
    >>> asset = load_gltf("CesiumMan.glb")                       # doctest: +SKIP
    >>> [c.name for c in asset.animations], len(asset.primitives)  # doctest: +SKIP
    (['animation_0'], 1)
    """
    import pygltflib

    r = _Reader(Path(path))
    r.read()
    nodes = r.items("nodes")
    if not nodes:
        raise r.error("the file has no nodes, so no skeleton")
    order, parent_old = _node_order(r)
    new_index = np.empty(len(order), dtype=np.int64)
    new_index[order] = np.arange(len(order))
    names_old = _unique_names(r, len(order))
    parents = [int(new_index[parent_old[o]]) if parent_old[o] >= 0 else -1 for o in order]
    hierarchy = Hierarchy([names_old[o] for o in order], parents)
    base_pose = _base_pose(r, order)

    skins = [_skin(r, k, new_index) for k in range(len(r.items("skins")))]
    primitives: list[Primitive] = []
    meshes = r.items("meshes")
    for new, old in enumerate(order):
        node = nodes[old]
        if node.mesh is None:
            continue
        m_i = r.index(node.mesh, len(meshes), f"node {old} mesh", "meshes")
        mesh = r.item("meshes", m_i, pygltflib.Mesh)
        if node.skin is None:
            skin_i = len(skins)
            skins.append(Skin(name=f"{hierarchy.names[new]} (rigid)", joints=np.array([new]), inverse_bind_matrices=np.eye(4)[None]))
        else:
            skin_i = r.index(node.skin, len(r.items("skins")), f"node {old} skin", "skins")
        prims = mesh.primitives if isinstance(mesh.primitives, list) else None
        if not prims:
            raise r.error(f"mesh {m_i} has no primitives")
        base = mesh.name if isinstance(mesh.name, str) and mesh.name else f"mesh_{m_i}"
        for p_i, prim in enumerate(prims):
            name = base if len(prims) == 1 else f"{base}.{p_i}"
            primitives.append(_primitive(r, m_i, p_i, prim, new, skin_i, skins[skin_i], name, node.skin is None))
    if not primitives:
        raise r.error("no mesh nodes: nothing to skin")
    used: set[str] = set()
    clips = [_clip(r, a_i, anim, new_index, used) for a_i, anim in enumerate(r.items("animations"))]
    copyright = getattr(r.doc.asset, "copyright", None) if r.doc.asset is not None else None
    return SkinnedAsset(
        name=r.path.stem,
        hierarchy=hierarchy,
        base_pose=base_pose,
        skins=skins,
        primitives=primitives,
        animations=clips,
        attribution=copyright if isinstance(copyright, str) else "",
        source=str(r.path),
    )
