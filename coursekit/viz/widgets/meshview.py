r"""A skinned mesh drawn by the browser (WebGL2): the kernel sends the mesh once, then only the joints.

Rendering a frame in the kernel (VTK on software OpenGL, then a PNG) is what held chapter 05, 06 and
09's apps below 15 frames a second on a 2-core machine. :class:`SkinnedMeshView` moves the drawing to the
page, as a game does: the bind-pose mesh (positions, normals, four joint indices and weights a vertex,
colours) goes to the page once, and a frame is only the **skinning palette** -- the skinning matrices
:math:`S = K B` (LBS and the rigid bind) or their unit dual quaternions (DQS), a few hundred bytes --
and the skeleton's joint positions. The vertex shader skins every vertex on the GPU.

There is one definition of each method in the course: the page runs chapter 10's shaders
(``coursekit/gpu/shaders/lbs.vert`` and ``dqs.vert``, DQS with its sign check) as they are, wrapped
by :func:`vertex_shader` into a WebGL2 program that also projects and shades. The rigid bind is LBS
with one influence of weight 1 a vertex, its strongest (:func:`coursekit.skinning.strongest_influence`,
the first on ties), chosen here once per mesh, as :mod:`coursekit.skinning` does per frame.

Wire format (all little-endian; arrays row-major, C order; points are column vectors, :math:`p' = M p`):

- mesh, once (binary ``Bytes`` traits, so they travel as websocket buffers, never as JSON numbers):
  ``positions`` and ``normals`` ``(v, 3) float32`` (bind pose, metres), ``indices`` ``(f, 3) uint32``
  (counter-clockwise triangles), ``joints`` ``(v, 4) int32`` (rows of the palette: every skin's joints
  one after the other), ``weights`` ``(v, 4) float32`` (rows summing to 1), ``colors`` ``(v, 3)`` or
  ``(f, 3) uint8`` (``color_per``: "vertex" or "face");
- a frame: ``skin`` ``(j, 3, 4) float32`` for ``method="lbs"``, the top three rows of each :math:`S_n`,
  or ``(j, 2, 4) float32`` for ``"dqs"``, each joint's real then dual part as GLSL's ``(x, y, z, w)``,
  ``w`` the scalar -- the float texture chapter 10's shaders read, texel ``(c, n)``;
  ``skeleton`` ``(m, 3) float32`` joint positions, ``bones`` ``(l, 2) int32`` pairs of rows of ``skeleton``;
- the camera: ``view_matrix`` and ``projection``, 16 floats each, **column-major** (as WebGL's
  ``uniformMatrix4fv`` takes them with ``transpose=false``), OpenGL clip space (NDC z in [-1, 1]).

The page's root element has class ``ck-view`` and an attribute ``data-ck-frame`` counting the frames it
has shown (WebGL frames, or the still while it has none), so that a benchmark can see a new figure.
``value`` is a PNG still of the same view (made by the kernel's pyvista path): shown until the first
WebGL frame, where WebGL2 is missing (the page then asks for PNG frames), and read by tests.
"""

from __future__ import annotations

import time
from pathlib import Path

import anywidget
import numpy as np
import traitlets as T

from ...errors import ShaderError

__all__ = [
    "SkinnedMeshView",
    "MAX_JOINTS",
    "influences",
    "mesh_buffers",
    "palette",
    "camera_matrices",
    "clipping_range",
    "vertex_shader",
    "FRAGMENT_SHADER",
    "page_unsupported",
    "hex_colors",
]

#: Joints the palette may hold: its texture has one row a joint, and WebGL2 guarantees textures of
#: 2048 texels a side (``MAX_TEXTURE_SIZE``), so no uniform array limits it.
MAX_JOINTS = 2048
#: Influences a vertex the shaders take (one ``ivec4`` and one ``vec4`` attribute), as chapter 10's.
MAX_INFLUENCES = 4
#: Shader of each method on the page: the rigid bind is LBS with one influence of weight 1.
SHADER_OF = {"rigid": "lbs", "lbs": "lbs", "dqs": "dqs"}

# WebGL2 is GLSL ES 3.00: chapter 10's desktop "#version 330 core" becomes this header; float textures
# need highp samplers and integer attributes highp ints.
_HEADER = """#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
"""

# What the page adds around chapter 10's skinning: its main() becomes skin_vertex(), which reads the
# global `position` and writes `skinned`; main() runs it twice, at the vertex and one `reach` along its
# bind normal, and the difference is the normal moved by the vertex's blended 3x3 (the engines' normal,
# coursekit.skinning.measure.blended_normals; under DQS the blended rotation), with no second copy of
# either method's math.
_MAIN = """
in vec3 bind_position;  // bind-pose vertex (metres)
in vec3 bind_normal;    // its unit normal
in vec3 color;          // RGB, 0..1
in vec3 corner;         // (1,0,0), (0,1,0), (0,0,1) at a triangle's corners, for the edges
uniform mat4 view;
uniform mat4 projection;
uniform float reach;    // metres along the normal: about the mesh's size, for float32 precision
out vec3 v_normal;      // in camera space
out vec3 v_color;
out vec3 v_corner;

void main() {
    position = bind_position + reach * bind_normal;
    skin_vertex();
    vec3 tip = skinned;
    position = bind_position;
    skin_vertex();
    v_normal = mat3(view) * (tip - skinned);
    v_color = color;
    v_corner = corner;
    gl_Position = projection * view * vec4(skinned, 1.0);
}
"""

#: The page's fragment shader: a headlight (Lambert, two-sided as VTK lights by default, plus ambient),
#: and optional edges drawn from the corners' barycentric coordinates.
FRAGMENT_SHADER = """#version 300 es
precision highp float;
in vec3 v_normal;
in vec3 v_color;
in vec3 v_corner;
uniform float opacity;
uniform float edges;    // 1: darken the triangles' edges (pyvista's show_edges), 0: none
uniform vec3 edge_color;
out vec4 frag;

void main() {
    vec3 n = normalize(v_normal);
    float lambert = abs(n.z);  // camera space: the light shines along -z from the eye
    vec3 c = v_color * (0.25 + 0.75 * lambert);
    if (edges > 0.5) {
        vec3 d = fwidth(v_corner);
        vec3 a = smoothstep(vec3(0.0), 1.5 * d, v_corner);
        c = mix(edge_color, c, min(min(a.x, a.y), a.z));
    }
    frag = vec4(c, opacity);
}
"""


def vertex_shader(method: str) -> str:
    """The page's vertex shader for ``method``: chapter 10's ``lbs.vert`` or ``dqs.vert``, made GLSL ES 3.00.

    The shipped file is used as it is, with three textual changes: the ``#version`` line, its
    ``position`` attribute made a global that ``main`` sets, and its ``main`` renamed ``skin_vertex``;
    then the page's own ``main`` (projection and the normal) follows.

    Parameters
    ----------
    method : {"rigid", "lbs", "dqs"}

    Returns
    -------
    str
        GLSL ES 3.00 source.

    Raises
    ------
    ShaderError
        If the shipped shader no longer has the lines this wrapping relies on.
    """
    from ...gpu.shaders import shader_source

    name = SHADER_OF[method]
    source = shader_source(f"{name}.vert")
    version, _, body = source.partition("\n")
    edits = (("in vec3 position;", "vec3 position;  "), ("void main()", "void skin_vertex()"))
    for old, new in edits:
        if body.count(old) != 1 or not version.startswith("#version"):
            raise ShaderError(f"{name}.vert: expected one {old!r} after its #version line; the page's wrapping "
                              "(coursekit.viz.widgets.meshview.vertex_shader) must follow the shader's changes")
        body = body.replace(old, new)
    return _HEADER + body + _MAIN


def influences(joints, weights, rigid: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Four influences a vertex for the shaders: weight rows rescaled to sum to 1, padded with weight 0.

    Parameters
    ----------
    joints : (v, k) int, k <= 4
    weights : (v, k) float
    rigid : bool
        The rigid bind: each vertex's strongest influence (ties: the first, as
        :func:`coursekit.skinning.strongest_influence`) with weight 1.

    Returns
    -------
    joints : (v, 4) int32
    weights : (v, 4) float32

    Raises
    ------
    SkinError
        More than 4 influences a vertex (see :func:`page_unsupported`).
    """
    from ...errors import SkinError
    from ...skinning import strongest_influence

    J = np.asarray(joints, dtype=np.int64).reshape(len(joints), -1)
    W = np.asarray(weights, dtype=np.float64).reshape(J.shape)
    v, k = J.shape
    J4 = np.zeros((v, MAX_INFLUENCES), np.int32)
    W4 = np.zeros((v, MAX_INFLUENCES), np.float32)
    if rigid:
        J4[:, 0] = strongest_influence(J, W)
        W4[:, 0] = 1.0
        return J4, W4
    if k > MAX_INFLUENCES:
        raise SkinError(f"joints: {k} influences a vertex; the page's shaders take {MAX_INFLUENCES}")
    total = W.sum(axis=1, keepdims=True)
    # as coursekit.skinning's mesh_positions does for file weights (quantized to 1/255 in glTF)
    J4[:, :k], W4[:, :k] = J, W / np.where(total > 0, total, 1.0)
    return J4, W4


def page_unsupported(asset) -> str | None:
    """Why the page cannot draw ``asset`` exactly as :mod:`coursekit.skinning` skins it, or None if it can.

    The page takes up to :data:`MAX_INFLUENCES` influences a vertex and :data:`MAX_JOINTS` joints, and
    no morph targets (they change the bind-space mesh every frame, which the page holds once).
    """
    joints = sum(len(s.joints) for s in asset.skins)
    if joints > MAX_JOINTS:
        return f"{joints} joints; the page's palette holds {MAX_JOINTS}"
    for p in asset.primitives:
        k = np.shape(p.joints)[1] if np.ndim(p.joints) == 2 else 1
        if k > MAX_INFLUENCES:
            return f"primitive {p.name!r} has {k} influences a vertex; the page's shaders take {MAX_INFLUENCES}"
        if p.morph_count:
            return f"primitive {p.name!r} has morph targets; the page holds the bind-pose mesh once"
    return None


def mesh_buffers(asset, method: str = "lbs") -> dict[str, np.ndarray]:
    """The bind-pose mesh of every primitive, concatenated, in the page's layout (see the module docstring).

    Each primitive's joint indices are shifted by its skin's first row in the palette
    (:func:`palette` stacks the skins in order).

    Returns
    -------
    dict
        ``positions (v, 3) float32``, ``normals (v, 3) float32`` (stored, else area-weighted from the
        bind pose), ``indices (f, 3) uint32``, ``joints (v, 4) int32``, ``weights (v, 4) float32``.
    """
    from ...skinning import vertex_normals

    starts = np.cumsum([0] + [len(s.joints) for s in asset.skins])
    out: dict[str, list] = {k: [] for k in ("positions", "normals", "indices", "joints", "weights")}
    offset = 0
    for p in asset.primitives:
        P = np.asarray(p.positions, dtype=np.float64)
        F = np.asarray(p.faces, dtype=np.int64).reshape(-1, 3)
        N = vertex_normals(P, F) if p.normals is None else np.asarray(p.normals, dtype=np.float64)
        J, W = influences(p.joints, p.weights, rigid=method == "rigid")
        out["positions"].append(P)
        out["normals"].append(N)
        out["indices"].append(F + offset)
        out["joints"].append(J + np.int32(starts[p.skin]))
        out["weights"].append(W)
        offset += len(P)
    kinds = {"positions": np.float32, "normals": np.float32, "indices": np.uint32, "joints": np.int32,
             "weights": np.float32}
    width = {"positions": 3, "normals": 3, "indices": 3, "joints": 4, "weights": 4}
    return {k: np.ascontiguousarray(np.concatenate(v) if v else np.zeros((0, width[k])), dtype=kinds[k])
            for k, v in out.items()}


def palette(skins, method: str = "lbs") -> np.ndarray:
    r"""One frame's texels: every skin's skinning matrices (or dual quaternions), one row a joint.

    Parameters
    ----------
    skins : list of (j_s, 4, 4) float
        :math:`S = K B` per skin (:meth:`SkinnedAsset.skinning_matrices_from`).
    method : {"rigid", "lbs", "dqs"}

    Returns
    -------
    (j, 3, 4) float32 or (j, 2, 4) float32
        LBS and rigid: rows 0..2 of each :math:`S_n`. DQS: each :math:`\hat Q_n`'s real part, then
        its dual part, as ``(x, y, z, w)`` (chapter 10's texture layout; the sign as
        :func:`coursekit.skinning.dqs.skin_dual_quaternions` gives it, the shader's sign check does
        the rest).

    Raises
    ------
    MatrixError
        DQS of a matrix with scale or shear (as :func:`coursekit.skinning.dqs` raises).
    """
    from ...gpu.skinning import bone_texels

    S = np.concatenate([np.asarray(s, dtype=np.float64).reshape(-1, 4, 4) for s in skins]) if skins else np.zeros((0, 4, 4))
    if not len(S):
        return np.zeros((0, 3 if SHADER_OF[method] == "lbs" else 2, 4), np.float32)
    return bone_texels(S, SHADER_OF[method])


def clipping_range(position, focal_point, bounds) -> tuple[float, float]:
    """Near and far distances (metres, along the view direction) that hold the box ``bounds`` ``(2, 3)``.

    The box is the whole clip's (:func:`coursekit.viz.widgets.ch06.clip_bounds`), so one range serves
    every frame; 1 % of slack each way, and a near plane never closer than 1/1000 of the far one
    (depth precision).
    """
    from itertools import product

    eye = np.asarray(position, dtype=float)
    forward = np.asarray(focal_point, dtype=float) - eye
    forward /= np.linalg.norm(forward)
    depth = (np.array(list(product(*np.asarray(bounds, dtype=float).T))) - eye) @ forward
    far = max(float(depth.max()) * 1.01, 1e-6)
    return max(float(depth.min()) * 0.99, far * 1e-3), far


def camera_matrices(position, focal_point, view_up, view_angle: float, aspect: float,
                    near: float, far: float) -> tuple[np.ndarray, np.ndarray]:
    r"""View and projection matrices of a VTK (pyvista) camera, OpenGL conventions, column vectors.

    .. math::

        V = \begin{pmatrix} R & -R e \\ 0 & 1 \end{pmatrix},\quad
        R = \begin{pmatrix} s^\top \\ u^\top \\ -f^\top \end{pmatrix},\qquad
        P = \begin{pmatrix} c / a & 0 & 0 & 0 \\ 0 & c & 0 & 0 \\
            0 & 0 & \frac{n + f_z}{n - f_z} & \frac{2 n f_z}{n - f_z} \\ 0 & 0 & -1 & 0 \end{pmatrix}

    with :math:`e` the eye, :math:`f` the unit view direction, :math:`s = f \times up` normalized,
    :math:`u = s \times f`, :math:`c = \cot(\theta / 2)`, θ the vertical view angle, a = width / height,
    n, f_z the near and far distances: VTK's perspective camera (window centre 0, no shear).

    Parameters
    ----------
    position, focal_point, view_up : (3,) float
        ``camera.position``, ``camera.focal_point``, ``camera.up``.
    view_angle : float
        Degrees, vertical (VTK's default).
    aspect : float
        Viewport width over height.
    near, far : float
        Metres (:func:`clipping_range`).

    Returns
    -------
    view, projection : (4, 4) float64
        Row-major here; send ``M.T.ravel()`` for WebGL (column-major).
    """
    eye = np.asarray(position, dtype=float)
    f = np.asarray(focal_point, dtype=float) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, np.asarray(view_up, dtype=float))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    V = np.eye(4)
    V[:3, :3] = np.stack([s, u, -f])
    V[:3, 3] = -V[:3, :3] @ eye
    c = 1.0 / np.tan(np.radians(view_angle) / 2)
    P = np.zeros((4, 4))
    P[0, 0], P[1, 1] = c / aspect, c
    P[2, 2], P[2, 3] = (near + far) / (near - far), 2 * near * far / (near - far)
    P[3, 2] = -1.0
    return V, P


def hex_colors(rgba) -> list[str]:
    """``#rrggbb`` strings of colours ``(n, 3 or 4)`` in [0, 1]."""
    c = np.clip(np.round(255 * np.asarray(rgba, dtype=float)[:, :3]), 0, 255).astype(int)
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in c]


def _u8(rgb) -> np.ndarray:
    return np.ascontiguousarray(np.clip(np.round(255 * np.asarray(rgb, dtype=float)[:, :3]), 0, 255), dtype=np.uint8)


class SkinnedMeshView(anywidget.AnyWidget):
    """A skinned mesh drawn in the page with WebGL2; see the module docstring for what is sent and how.

    Build it with the mesh (:meth:`set_mesh`), the camera (:meth:`set_camera`) and colours
    (:meth:`set_colors`); then each frame is one :meth:`set_frame`. Show a still with
    :meth:`coursekit.viz.widgets.base.App.show_png` (it sets ``value`` and the CSS size).

    Parameters
    ----------
    size : (int, int)
        CSS pixels of the view.
    view_scale : float
        Canvas pixels per CSS pixel (2 for high-DPI screens).

    Attributes
    ----------
    fallbacks : list of str
        Why this view draws PNG frames instead (``png_frames``): an asset the page cannot skin
        exactly, or a page without WebGL2. Empty while the page draws.
    page_ms : float or None
        The page's last reported time to draw a frame (milliseconds), None before any.
    """

    _esm = Path(__file__).with_name("meshview.js")

    size = T.Tuple(T.Int(), T.Int(), default_value=(560, 440)).tag(sync=True)
    view_scale = T.Float(2.0).tag(sync=True)
    value = T.Bytes(b"").tag(sync=True)
    png_frames = T.Bool(False).tag(sync=True)
    vertex_shaders = T.Dict().tag(sync=True)
    fragment_shader = T.Unicode(FRAGMENT_SHADER).tag(sync=True)
    method = T.Unicode("lbs").tag(sync=True)
    positions = T.Bytes(b"").tag(sync=True)
    normals = T.Bytes(b"").tag(sync=True)
    indices = T.Bytes(b"").tag(sync=True)
    joints = T.Bytes(b"").tag(sync=True)
    weights = T.Bytes(b"").tag(sync=True)
    colors = T.Bytes(b"").tag(sync=True)
    color_per = T.Unicode("vertex").tag(sync=True)
    joint_count = T.Int(0).tag(sync=True)
    reach = T.Float(1.0).tag(sync=True)
    skin = T.Bytes(b"").tag(sync=True)
    skeleton = T.Bytes(b"").tag(sync=True)
    bones = T.Bytes(b"").tag(sync=True)
    show_skeleton = T.Bool(True).tag(sync=True)
    #: A point ``[x, y, z]`` drawn as a crimson disc over the mesh (a target), or ``[]`` for none.
    marker = T.List(T.Float(), default_value=[]).tag(sync=True)
    xray = T.Bool(False).tag(sync=True)
    edges = T.Bool(False).tag(sync=True)
    view_matrix = T.List(T.Float(), default_value=list(np.eye(4).ravel())).tag(sync=True)
    projection = T.List(T.Float(), default_value=list(np.eye(4).ravel())).tag(sync=True)
    background = T.Unicode("#ffffff").tag(sync=True)
    label = T.Unicode("").tag(sync=True)
    key = T.Dict().tag(sync=True)
    frame = T.Int(0).tag(sync=True)
    # Play without waiting for the kernel: the page follows the Play widget `play` itself (its value, in
    # the page), and `ahead` holds the frames of the ticks after `frame_tick` (the tick of the frame in
    # `skin`), as the kernel will compute them; the page draws each tick's frame as the tick comes
    play = anywidget.WidgetTrait().tag(sync=True)
    frame_tick = T.Int(0).tag(sync=True)
    ahead = T.Bytes(b"").tag(sync=True)
    ahead_skeleton = T.Bytes(b"").tag(sync=True)

    def __init__(self, size=(560, 440), view_scale: float = 2.0, **kwargs):
        super().__init__(size=tuple(int(n) for n in size), view_scale=float(view_scale),
                         vertex_shaders={m: vertex_shader(m) for m in ("lbs", "dqs")}, **kwargs)
        self.fallbacks: list[str] = []
        self.page_ms: float | None = None
        self._on_fallback: list = []
        self.on_msg(self._page_message)

    # -- the page's messages ------------------------------------------------------------------------

    def _page_message(self, _widget, content, _buffers) -> None:
        if not isinstance(content, dict):
            return
        if content.get("event") == "drawn":
            self.page_ms = float(content.get("ms", 0.0))
        elif content.get("event") == "fallback":
            self.fall_back(f"the page: {content.get('reason', 'no WebGL2')}")

    def fall_back(self, reason: str) -> None:
        """Draw PNG frames from now on (``value``), and say why in :attr:`fallbacks`; callbacks run."""
        self.fallbacks.append(str(reason))
        self.png_frames = True
        for callback in list(self._on_fallback):
            callback(reason)

    def on_fallback(self, callback) -> None:
        """Call ``callback(reason)`` when the view falls back to PNG frames (e.g. to redraw as PNG)."""
        self._on_fallback.append(callback)

    # -- what the page draws ------------------------------------------------------------------------

    def set_mesh(self, buffers: dict[str, np.ndarray], joint_count: int, bones=None) -> None:
        """Send the bind-pose mesh (:func:`mesh_buffers`) once; ``bones`` ``(l, 2)`` pairs of skeleton rows."""
        P = buffers["positions"]
        diagonal = float(np.linalg.norm(np.ptp(P, axis=0))) if len(P) else 1.0
        with self.hold_sync():
            for name in ("positions", "normals", "indices", "joints", "weights"):
                setattr(self, name, buffers[name].tobytes())
            self.joint_count = int(joint_count)
            self.reach = max(diagonal, 1e-6)
            if bones is not None:
                self.bones = np.ascontiguousarray(bones, dtype=np.int32).tobytes()

    def set_influences(self, buffers: dict[str, np.ndarray], method: str) -> None:
        """New joints and weights (the rigid bind's or the weighted ones) and the method's shader."""
        with self.hold_sync():
            self.joints = buffers["joints"].tobytes()
            self.weights = buffers["weights"].tobytes()
            self.method = SHADER_OF[method]

    def set_colors(self, rgb, per: str = "vertex", key: dict | None = None) -> None:
        """Colours ``(v, 3)`` (per vertex, interpolated) or ``(f, 3)`` (per face, flat), RGB in [0, 1]."""
        with self.hold_sync():
            self.colors = _u8(rgb).tobytes()
            self.color_per = per
            if key is not None:
                self.key = key

    def set_camera(self, camera, bounds, aspect: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Send a pyvista camera's view and projection, clipped to ``bounds`` ``(2, 3)``; returns (V, P)."""
        aspect = self.size[0] / self.size[1] if aspect is None else aspect
        near, far = clipping_range(camera.position, camera.focal_point, bounds)
        V, P = camera_matrices(camera.position, camera.focal_point, camera.up, camera.view_angle, aspect, near, far)
        with self.hold_sync():
            self.view_matrix = [float(x) for x in V.T.ravel()]
            self.projection = [float(x) for x in P.T.ravel()]
        return V, P

    def set_frame(self, skins, method: str, skeleton=None, tick: int = 0, ahead=()) -> float:
        """Send one frame: the palette of ``skins`` (per skin ``(j, 4, 4)`` S) and the joint positions ``(m, 3)``.

        ``tick`` is the Play's value this frame is for; ``ahead``, ``(skins, skeleton)`` of the ticks
        after it (``skeleton`` None for a view without one), lets the page play on by itself while the
        next messages are under way
        (``(n, j, 3 or 2, 4) float32`` and ``(n, m, 3) float32`` on the wire).

        Returns
        -------
        float
            Seconds spent packing and sending.
        """
        t0 = time.perf_counter()
        texels = palette(skins, method)
        with self.hold_sync():
            self.method = SHADER_OF[method]
            self.skin = texels.tobytes()
            if skeleton is not None:
                self.skeleton = np.ascontiguousarray(skeleton, dtype=np.float32).tobytes()
            self.frame_tick = int(tick)
            if ahead or self.ahead:
                self.ahead = b"".join(palette(S, method).tobytes() for S, _ in ahead)
                self.ahead_skeleton = b"".join(np.ascontiguousarray(j, dtype=np.float32).tobytes() for _, j in ahead
                                               if j is not None)
            self.frame += 1
        return time.perf_counter() - t0
