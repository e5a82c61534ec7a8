r"""Scenes of skinned meshes, skeletons and weights (chapters 05, 06).

- :func:`joint_weights`: the weight one joint has at every vertex (the slides' "paint skin weights" view);
- :func:`plot_skinned`: a matplotlib figure of a skinned asset at one time, coloured by a joint's weights,
  with its skeleton (bones as lines, joints as dots);
- :class:`SkinnedScene`: the same scene kept alive for animation. :meth:`SkinnedScene.update` skins the
  mesh and writes the new points *into* the existing pyvista mesh (or matplotlib collection), never
  rebuilding an actor, and records how long skinning and drawing took;
- :func:`show_skinned`: a pyvista scene where VTK renders, else the matplotlib figure (with a notice).

Colour says one of two things, and each has its key. Under a weighted method colour is a joint's
**weight** (viridis, 0 to 1, with a colour bar). Under the rigid bind every weight is 0 or 1, so a
colour map would only invent a gradient across the faces that straddle two joints: there colour is the
**joint** of each face (a categorical palette, with a legend), and the chosen joint is drawn at full
strength while the others are faded.

pyvista is imported only inside functions, through :mod:`coursekit.viz.render`.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..assets import SkinnedAsset
from ..errors import AssetError
from ..skinning.measure import joint_weights
from . import render

__all__ = [
    "setup_axes",
    "joint_weights",  # computed in coursekit.skinning.measure, re-exported
    "skeleton_segments",
    "plot_skinned",
    "plot_weight_sums",
    "plot_frames",
    "plot_methods",
    "plot_weight_profile",
    "SkinnedScene",
    "up_axis",
    "vertex_joints",
    "face_joints",
    "joint_palette",
    "rigid_face_colors",
    "add_key",
    "show_skinned",
]

_BONE = "#303030"
_JOINT = "#d62728"
_CMAP = "viridis"
_FADE = 0.45  # how far the joints other than the chosen one are mixed toward white under the rigid bind
_LEGEND_MAX = 16  # joints named in a rigid bind's legend (the rest are counted)


def skeleton_segments(asset: SkinnedAsset, K: np.ndarray, joints_only: bool = True):
    """Joint positions and parent-child bone segments from world transforms K ``(n, 4, 4)``.

    Returns
    -------
    points : (m, 3) float
        Positions of the shown nodes (the skins' joints, or every node).
    lines : (l, 2) int
        Index pairs into ``points``: one per node whose parent is shown too.
    """
    if joints_only and asset.skins:
        shown = np.unique(np.concatenate([np.asarray(s.joints) for s in asset.skins]))
    else:
        shown = np.arange(len(asset.hierarchy))
    where = -np.ones(len(asset.hierarchy), dtype=np.int64)
    where[shown] = np.arange(len(shown))
    parents = asset.hierarchy.parents
    lines = [(where[parents[n]], where[n]) for n in shown if parents[n] >= 0 and where[parents[n]] >= 0]
    return K[shown, :3, 3], np.array(lines, dtype=np.int64).reshape(-1, 2)


def _frame_data(asset: SkinnedAsset, animation, time: float, method: str, normals: bool = False):
    """One frame of the pipeline: K, the skinned positions per primitive, and (if asked) unit normals.

    Positions and normals are the method's own, from the skinning registry
    (:func:`coursekit.skinning.method`), with the weights rescaled as
    :meth:`SkinnedAsset.skinned_normals` does; a primitive that stores no normals gets the area-weighted
    normals of its skinned triangles. Morph targets apply first, in bind space, as in
    :meth:`SkinnedAsset.skinned_positions`.
    """
    from .. import skinning as sk

    m = sk.method(method)
    K = asset.world_transforms(animation, time)
    S = asset.skinning_matrices_from(K)
    prims = asset.morphed_primitives(animation, time)
    positions = [m.mesh_positions(p.positions, p.joints, p.weights, S[p.skin]) for p in prims]
    if not normals:
        return K, positions
    out = [
        m.mesh_normals(p.positions, p.normals, p.faces, p.joints, p.weights, S[p.skin], skinned=pos)
        for p, pos in zip(prims, positions)
    ]
    return K, positions, out


def _colors(asset, joint, method="lbs"):
    """Per-vertex weight of ``joint`` (None without a joint); only for the weighted methods."""
    if joint is None:
        return None
    return np.concatenate(joint_weights(asset, joint))


def vertex_joints(asset: SkinnedAsset) -> np.ndarray:
    """The hierarchy node that moves each vertex under the rigid bind (its strongest influence), all primitives.

    Returns
    -------
    nodes : (v,) int
        Node indices into ``asset.hierarchy``, primitives one after the other.
    """
    from ..skinning import strongest_influence

    parts = [np.asarray(asset.skins[p.skin].joints)[strongest_influence(p.joints, p.weights)] for p in asset.primitives]
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def face_joints(nodes: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The joint of each triangle: the one at least two of its corners share, else its first corner's.

    A rigid bind's triangle lies in one joint unless it is the strip that joins two (then it is drawn in
    one of them, never in a blend of colours that no vertex has).
    """
    a, b, c = np.asarray(nodes)[np.asarray(faces)].T
    return np.where(b == c, b, a)


def joint_palette(asset: SkinnedAsset) -> dict[int, np.ndarray]:
    """A categorical colour (RGBA, 0-1) for every node that moves at least one vertex under the rigid bind.

    tab10 and then Dark2, in node order (colours repeat past 18 joints).
    """
    import matplotlib

    nodes = [int(n) for n in np.unique(vertex_joints(asset))]
    # tab10, then Dark2: 18 colours that differ in hue (tab20's light/dark pairs are too alike once faded)
    colours = [matplotlib.colormaps["tab10"](k) for k in range(10)] + [matplotlib.colormaps["Dark2"](k) for k in range(8)]
    return {n: np.asarray(colours[k % len(colours)]) for k, n in enumerate(nodes)}


def rigid_face_colors(asset: SkinnedAsset, faces: np.ndarray, joint=None) -> np.ndarray:
    """Each face's colour under the rigid bind: its joint's palette colour, faded unless it is ``joint``.

    Parameters
    ----------
    asset : SkinnedAsset
    faces : (f, 3) int
        Triangles of all primitives, indices into their concatenated vertices.
    joint : int or str, optional
        The joint drawn at full strength (all of them when None).

    Returns
    -------
    rgba : (f, 4) float
        In [0, 1]; one of :func:`joint_palette`'s colours (or its faded version) per face, never a blend.
    """
    palette = joint_palette(asset)
    fj = face_joints(vertex_joints(asset), faces)
    rgba = np.array([palette[int(n)] for n in fj]).reshape(-1, 4)
    if joint is not None:
        other = fj != asset.hierarchy.index(joint)
        rgba[other, :3] = rgba[other, :3] * (1 - _FADE) + _FADE
    return rgba


def _legend_entries(asset: SkinnedAsset, joint=None) -> list[tuple[str, np.ndarray]]:
    palette = joint_palette(asset)
    chosen = None if joint is None else asset.hierarchy.index(joint)
    entries = []
    for n, c in palette.items():
        c = c.copy()
        if chosen is not None and n != chosen:
            c[:3] = c[:3] * (1 - _FADE) + _FADE
        entries.append((asset.hierarchy.names[n], c))
    return entries


def _legend_rows(asset: SkinnedAsset, joint=None) -> tuple[list[tuple[str, np.ndarray]], int]:
    """The rigid bind legend's rows (at most ``_LEGEND_MAX``, the highlighted joint always among them) and how many are left out."""
    entries = _legend_entries(asset, joint)
    if len(entries) <= _LEGEND_MAX:
        return entries, 0
    shown = entries[:_LEGEND_MAX]
    if joint is not None:
        name = asset.hierarchy.names[asset.hierarchy.index(joint)]
        if all(n != name for n, _ in shown):
            shown = shown[:-1] + [next(e for e in entries if e[0] == name)]
    return shown, len(entries) - len(shown)


def add_key(fig, scenes) -> None:
    """The figure's key: a colour bar where colour is a weight, a legend of joints where it is the rigid bind's joint.

    One key of each kind for the whole figure (the panels share it): the legend in the figure's left
    margin, the colour bar right of the last weighted panel.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    scenes : list of SkinnedScene
        The matplotlib scenes drawn in ``fig``.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch

    rigid = [sc for sc in scenes if sc.categorical]
    weighted = [sc for sc in scenes if not sc.categorical and sc.joint is not None]
    if rigid:
        shown, more = _legend_rows(rigid[0].asset, rigid[0].joint)
        handles = [Patch(facecolor=c, edgecolor="0.3", linewidth=0.4, label=name) for name, c in shown]
        if more:
            handles.append(Patch(facecolor="white", edgecolor="white", label=f"... {more} more"))
        title = "joint (rigid bind)" if rigid[0].joint is None else f"joint (rigid bind);\n{rigid[0]._joint_name()} highlighted"
        fig.legend(handles=handles, loc="center left", bbox_to_anchor=(0.0, 0.5), fontsize=7, title=title,
                   title_fontsize=7, frameon=False)
    if weighted:
        # in the right margin that the panels left free, so that no panel shrinks for it
        width = fig.get_size_inches()[0]
        right = max(sc.ax.get_position().x1 for sc in weighted)
        cax = fig.add_axes((right + 0.35 / width, 0.25, 0.12 / width, 0.5), label="<colorbar>")
        bar = fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), matplotlib.colormaps[_CMAP]), cax=cax)
        bar.set_label(f"weight of {weighted[0]._joint_name()}", fontsize=8)
        bar.ax.tick_params(labelsize=7)


def up_axis(asset: SkinnedAsset) -> str:
    """"z" for assets made z-up (Doom 3's MD5), else "y" (glTF and coursekit's own)."""
    return "z" if str(asset.source).lower().endswith(".md5mesh") or asset.name.lower().startswith("md5") else "y"


def setup_axes(ax, pts: np.ndarray, view: tuple[float, float], up: str = "y"):
    """Frame a matplotlib 3D axes on ``pts`` (N, 3) seen from ``view`` = (elevation, azimuth) degrees, ``up`` the
    model's up axis: equal scale on all axes, a cube 5 % larger than the points' largest extent."""
    q = _yup(pts, up)
    lo, hi = q.min(0), q.max(0)
    c, r = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-6) * 1.05
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=view[0], azim=view[1])
    from matplotlib.ticker import MaxNLocator

    # three ticks an axis and small labels: matplotlib's 3D axes otherwise crowd their ticks into the
    # axis labels, and the default label distance pushes the vertical label out of the panel
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(3))
    ax.tick_params(labelsize=7, pad=0)
    ax.set_xlabel("x", fontsize=8, labelpad=-4)
    ax.set_ylabel("z" if up == "y" else "y", fontsize=8, labelpad=-4)
    ax.set_zlabel(f"{up} (up)", fontsize=8, labelpad=-4)


def _yup(p: np.ndarray, up: str = "y") -> np.ndarray:
    # matplotlib's 3D axes are z-up: a y-up asset is drawn as (x, z, y)
    return p[..., [0, 2, 1]] if up == "y" else p


def plot_skinned(
    asset: SkinnedAsset,
    animation=0,
    time: float = 0.0,
    method: str = "lbs",
    joint: int | str | None = None,
    ax=None,
    view: tuple[float, float] = (15.0, -60.0),
    title: str | None = None,
    skeleton: bool = True,
    max_faces: int = 20000,
):
    """A matplotlib figure of ``asset`` skinned at ``time``, coloured by ``joint``'s weights (if given), with its key.

    Under ``method="rigid"`` the faces are coloured by joint instead (see the module docstring).

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    return SkinnedScene(asset, animation, time, method, joint, backend="matplotlib", ax=ax, view=view,
                        title=title, skeleton=skeleton, max_faces=max_faces).figure


def plot_weight_sums(asset: SkinnedAsset, scale: float, animation=None, time: float = 0.0, view=(15.0, -60.0)):
    """Side by side: the mesh skinned with its weights, and with every weight multiplied by ``scale``.

    With weights summing to :math:`\\sigma` instead of 1, the skinning equation gives
    :math:`\\sigma \\sum_i \\tilde w_i S_{n_i} v`: the mesh scales by σ toward the world origin.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .. import skinning as sk
    from .figure import Figure

    S = asset.skinning_matrices(animation, time)
    fig = Figure(figsize=(8, 4))
    shown = []
    for k, (factor, label) in enumerate(((1.0, "weights sum to 1"), (scale, f"weights sum to {scale:g}"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        pts_all = []
        for prim in asset.morphed_primitives(animation, time):
            p = sk.lbs(prim.positions, prim.joints, np.asarray(prim.weights) * factor, S[prim.skin], validate=False)
            pts_all.append(p)
            coll = Poly3DCollection(_yup(p, up_axis(asset))[prim.faces], facecolor="#9ecae1", edgecolor="#3182bd", linewidths=0.1, alpha=0.9)
            ax.add_collection3d(coll)
        shown.append((ax, np.concatenate(pts_all)))
        ax.scatter([0], [0], [0], color="k", s=20)
        ax.set_title(label)
    both = np.concatenate([p for _, p in shown] + [np.zeros((1, 3))])
    for ax, _ in shown:
        setup_axes(ax, both, view, up_axis(asset))
    fig.tight_layout()
    return fig


def _grid(n: int, size: float = 3.2, height: float | None = None, key: tuple[float, float] = (0.0, 0.0)):
    """``n`` 3D panels, with ``key`` inches free at the left (a legend) and at the right (a colour bar).

    Up to three panels make one row; more make two rows, so that the figure stays about as wide as a
    notebook's output (a wider one is scaled down until its labels cannot be read).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from .figure import Figure

    columns = n if n <= 3 else -(-n // 2)
    rows = -(-n // columns)
    row_height = height or size + 0.3
    width = size * columns + key[0] + key[1]
    fig = Figure(figsize=(width, row_height * rows))
    FigureCanvasAgg(fig)
    axes = []
    for i in range(n):
        r, c = divmod(i, columns)
        # explicit panel rectangles: tight_layout cannot see inside 3D axes and clips their labels
        left = (key[0] + c * size + 0.06 * size) / width
        bottom = (rows - 1 - r + 0.03) / rows
        axes.append(fig.add_axes((left, bottom, 0.86 * size / width, 0.86 / rows), projection="3d"))
    return fig, axes


def _key_width(methods, joint) -> tuple[float, float]:
    # inches for the key: a legend of joint names (rigid bind) at the left, a colour bar at the right
    # (0.3 in at the right in any case: the last panel's vertical axis label reaches past its rectangle)
    if joint is None:
        return 0.0, 0.3
    return (1.6 if "rigid" in methods else 0.0), (0.8 if any(m != "rigid" for m in methods) else 0.3)


def _same_limits(axes, scenes, view):
    pts = np.concatenate([np.concatenate(_frame_data(sc.asset, sc.animation, sc.time, sc.method)[1]) for sc in scenes])
    for ax in axes:
        setup_axes(ax, pts, view, scenes[0].up)


def plot_frames(asset: SkinnedAsset, animation=0, times=(0.0, 0.25, 0.5, 0.75), method: str = "lbs", joint=None,
                view=(15.0, -60.0), size: float = 3.2, max_faces: int = 8000):
    """A strip of matplotlib 3D views of ``asset`` at several ``times`` of one animation, on common axes.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    fig, axes = _grid(len(times), size, key=_key_width((method,), joint))
    scenes = []
    for ax, t in zip(axes, times):
        sc = SkinnedScene(asset, animation, t, method, joint, backend="matplotlib", ax=ax, view=view,
                          title=f"t = {t:.2f} s", max_faces=max_faces)
        scenes.append(sc)
    _same_limits(axes, scenes, view)
    add_key(fig, scenes)
    return fig


def plot_methods(asset: SkinnedAsset, animation=0, time: float = 0.0, methods=("rigid", "lbs"), joint=None,
                 view=(15.0, -60.0), size: float = 3.6, max_faces: int = 8000):
    """The same frame skinned by several methods side by side (e.g. rigid bind against linear blend).

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    from .. import skinning as sk

    fig, axes = _grid(len(methods), size, key=_key_width(methods, joint))
    scenes = [SkinnedScene(asset, animation, time, m, joint, backend="matplotlib", ax=ax, view=view,
                           title=sk.method(m).label, max_faces=max_faces) for ax, m in zip(axes, methods)]
    _same_limits(axes, scenes, view)
    add_key(fig, scenes)
    return fig


def plot_weight_profile(asset: SkinnedAsset, joints=None, axis: int = 0, ax=None, title: str | None = None):
    """Each joint's weight at every vertex against the vertices' coordinate along ``axis`` (x for the tube).

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from .figure import Figure

    if ax is None:
        fig = Figure(figsize=(6.0, 2.8))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    if joints is None:
        joints = sorted({int(j) for s in asset.skins for j in s.joints})
    x = np.concatenate([p.positions[:, axis] for p in asset.primitives])
    order = np.argsort(x, kind="stable")
    for j in joints:
        w = np.concatenate(joint_weights(asset, j))
        ax.plot(x[order], w[order], ".", markersize=3, label=asset.hierarchy.names[asset.hierarchy.index(j)])
    ax.set_xlabel("xyz"[axis] + " of the vertex (bind pose)")
    ax.set_ylabel("weight")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8, loc="center right")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


class SkinnedScene:
    """A skinned asset drawn once and then updated in place, frame after frame.

    Parameters
    ----------
    asset : SkinnedAsset
    animation, time, method
        The first frame (see :meth:`SkinnedAsset.skinned_positions`).
    joint : int or str, optional
        Colour the mesh by this joint's weights ("paint skin weights"); None for a plain colour.
    backend : {"auto", "pyvista", "matplotlib"}
        ``"auto"`` takes pyvista where VTK renders off screen, else matplotlib (with a one-line notice).
    ax : matplotlib 3D axes, optional
        Draw into these (matplotlib back end).
    pixel_ratio : float
        Image pixels per CSS pixel the pyvista frame is rendered for (``window_size`` is in image
        pixels): sizes given in pixels (text, bone width, joint dots) scale with it. At 2 or more the
        render is not multisampled: the browser's downscale smooths the edges (supersampling), and
        software OpenGL (llvmpipe) renders a 2x frame without MSAA faster than a 1x frame with it.

    Attributes
    ----------
    timings : dict
        Seconds spent by the last :meth:`update` in ``"skin"`` (pose, FK, S = K B, skinning) and in
        ``"draw"`` (writing points and colours, rendering).
    """

    def __init__(self, asset: SkinnedAsset, animation=0, time: float = 0.0, method: str = "lbs", joint=None,
                 backend: str = "auto", ax=None, view=(15.0, -60.0), title=None, skeleton: bool = True,
                 max_faces: int = 20000, window_size=None, xray: bool = False, up: str = "auto",
                 pixel_ratio: float = 1.0):
        if not isinstance(asset, SkinnedAsset):
            raise AssetError(f"SkinnedScene: expected a SkinnedAsset, got {type(asset).__name__}")
        if backend not in ("auto", "pyvista", "matplotlib"):
            raise AssetError(f"SkinnedScene: unknown backend {backend!r}; use 'auto', 'pyvista' or 'matplotlib'")
        self.asset = asset
        self.animation, self.time, self.method, self.joint = animation, float(time), method, joint
        self.skeleton = skeleton
        self.title = title
        self.xray = bool(xray)
        self.up = up_axis(asset) if up == "auto" else up
        self.categorical = method == "rigid" and joint is not None
        self.timings = {"skin": 0.0, "draw": 0.0}
        self._offsets = np.cumsum([0] + [len(p.positions) for p in asset.primitives])
        faces = [np.asarray(p.faces) + o for p, o in zip(asset.primitives, self._offsets[:-1])]
        self._faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
        if len(self._faces) > max_faces:  # matplotlib slows down with many polygons: draw every n-th
            self._faces_mpl = self._faces[:: int(np.ceil(len(self._faces) / max_faces))]
        else:
            self._faces_mpl = self._faces
        pv = None
        if backend in ("auto", "pyvista"):
            pv = render.pyvista()
            if pv is None:
                if backend == "pyvista":
                    raise AssetError("SkinnedScene: pyvista cannot render here; use backend='matplotlib'")
                render.notice()
        self.backend = "pyvista" if pv is not None else "matplotlib"
        t0 = _time.perf_counter()
        K, positions, normals = _frame_data(asset, animation, time, method, normals=True)
        self.timings["skin"] = _time.perf_counter() - t0
        if pv is not None:
            self._build_pyvista(pv, K, positions, normals, (520, 420) if window_size is None else window_size,
                                float(pixel_ratio))
        else:
            self._build_mpl(K, positions, ax, view, window_size, float(pixel_ratio))

    # -- building (once) ---------------------------------------------------------------------------

    def _build_pyvista(self, pv, K, positions, normals, window_size, pixel_ratio=1.0):
        pts = np.concatenate(positions)
        faces = np.hstack([np.full((len(self._faces), 1), 3), self._faces]).ravel()
        self.mesh = pv.PolyData(pts.copy(), faces)
        # our own skinned normals (rewritten every frame), not pyvista's smooth_shading, which would
        # shade a copy of the mesh with the bind pose's normals
        self.mesh.point_data["Normals"] = np.concatenate(normals)
        self.mesh.point_data.active_normals_name = "Normals"
        self.plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
        self._px = pixel_ratio
        if pixel_ratio >= 2:
            render.gl_call(self.plotter.disable_anti_aliasing)
        self._add_pyvista_mesh()
        jp, lines = skeleton_segments(self.asset, K)
        self.joints_poly = pv.PolyData(jp.copy())
        self.bones_poly = pv.PolyData(jp.copy(), lines=np.hstack([np.full((len(lines), 1), 2), lines]).ravel())
        if self.skeleton:
            self.plotter.add_mesh(self.bones_poly, color=_BONE, line_width=3 * pixel_ratio, render_lines_as_tubes=True)
            self.plotter.add_mesh(self.joints_poly, color=_JOINT, point_size=10 * pixel_ratio, render_points_as_spheres=True)
        if self.title:
            self.plotter.add_text(self.title, font_size=int(round(10 * pixel_ratio)))
        self.plotter.camera_position = "xy" if self.up == "y" else "xz"
        self.plotter.camera.azimuth = 30
        self.plotter.camera.elevation = 15
        self.plotter.reset_camera()
        self.figure = None

    def _add_pyvista_mesh(self):
        """The mesh's actor with its colours and key: weights on the points (smooth, with a colour bar),
        or the rigid bind's joints on the cells (flat, with a legend). Rebuilt only when that kind changes."""
        c = None if self.categorical else _colors(self.asset, self.joint, self.method)
        if self.categorical:
            rgba = rigid_face_colors(self.asset, self._faces, self.joint)
            self.mesh.cell_data["joint colour"] = (255 * rgba[:, :3]).round().astype(np.uint8)
            self.mesh_actor = self.plotter.add_mesh(self.mesh, scalars="joint colour", rgb=True, preference="cell")
            entries, more = _legend_rows(self.asset, self.joint)
            rows = [[name, col[:3]] for name, col in entries] + ([[f"... {more} more", (0.45, 0.45, 0.45)]] if more else [])
            self._legend = self.plotter.add_legend(rows, bcolor="white",
                                                   size=(0.22, min(0.06 * len(rows), 0.8)), loc="upper right",
                                                   face="rectangle")
        elif c is not None:
            self.mesh.point_data["weight"] = c
            self.mesh_actor = self.plotter.add_mesh(self.mesh, scalars="weight", cmap=_CMAP, clim=[0, 1],
                                  scalar_bar_args={"title": f"weight of\n{self._joint_name()}", "n_labels": 3, "fmt": "%.1f",
                                                   "vertical": True, "position_x": 0.8, "position_y": 0.12,
                                                   "height": 0.6, "width": 0.06, "title_font_size": int(round(12 * self._px)),
                                                   "label_font_size": int(round(11 * self._px))})
            for bar in self.plotter.scalar_bars.values():
                bar.SetVerticalTitleSeparation(int(round(6 * self._px)))  # the title's second line clear of the top label
        else:
            self.mesh_actor = self.plotter.add_mesh(self.mesh, color="#9ecae1")
        self.mesh_actor.prop.opacity = 0.45 if self.xray else 1.0

    def _rebuild_pyvista_mesh(self):
        self.plotter.remove_actor(self.mesh_actor)
        for title in list(self.plotter.scalar_bars.keys()):
            self.plotter.remove_scalar_bar(title)
        if getattr(self, "_legend", None) is not None:
            self.plotter.remove_legend()
            self._legend = None
        self._add_pyvista_mesh()

    def _build_mpl(self, K, positions, ax, view, window_size=None, pixel_ratio=1.0):
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        from .figure import Figure

        own = ax is None
        if own:
            # not through pyplot: the notebook shows the figure only where it is returned or drawn
            # window_size in pixels at 100 dpi per CSS pixel, so a screenshot has the size asked for
            dpi = 100 * pixel_ratio
            self.figure = Figure(figsize=(5.5, 5) if window_size is None else (window_size[0] / dpi, window_size[1] / dpi),
                                 dpi=dpi)
            FigureCanvasAgg(self.figure)
            left = 0.3 if self.categorical else 0.05
            ax = self.figure.add_axes((left, 0.05, 0.8 - left, 0.85), projection="3d")
        else:
            self.figure = ax.figure
        self.ax = ax
        pts = np.concatenate(positions)
        c = _colors(self.asset, self.joint, self.method)
        self._cmap = matplotlib.colormaps[_CMAP]
        self.poly = Poly3DCollection(self._q(pts)[self._faces_mpl], linewidths=0.05, edgecolor=(0, 0, 0, 0.15))
        self.ax = ax
        self._set_mpl_colors(c)
        ax.add_collection3d(self.poly)
        jp, lines = skeleton_segments(self.asset, K)
        self._lines = lines
        self.bone_artists = []
        self.joint_artist = None
        if self.skeleton:
            for a, b in lines:
                seg = self._q(jp[[a, b]])
                (ln,) = ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=_BONE, lw=2, zorder=5)
                self.bone_artists.append(ln)
            j = self._q(jp)
            self.joint_artist = ax.scatter(j[:, 0], j[:, 1], j[:, 2], color=_JOINT, s=12, depthshade=False, zorder=6)
        setup_axes(ax, pts, view, self.up)
        if self.title:
            ax.set_title(self.title, fontsize=10)
        elif self.joint is not None:
            ax.set_title(self._default_title(), fontsize=10)
        self.plotter = None
        self._own_figure = own
        if own:
            add_key(self.figure, [self])

    def _default_title(self) -> str:
        return "rigid bind: joint of each face" if self.categorical else f"weights of {self._joint_name()}"

    def _q(self, p: np.ndarray) -> np.ndarray:
        return _yup(p, self.up)

    def _joint_name(self) -> str:
        return self.asset.hierarchy.names[self.asset.hierarchy.index(self.joint)]

    def _set_mpl_colors(self, c):
        if self.categorical:
            self.poly.set_facecolor(rigid_face_colors(self.asset, self._faces_mpl, self.joint))
        elif c is None:
            self.poly.set_facecolor("#9ecae1")
        else:
            self.poly.set_facecolor(self._cmap(c[self._faces_mpl].mean(axis=1)))

    # -- updating (every frame) --------------------------------------------------------------------

    def set_xray(self, on: bool) -> None:
        """See-through mesh, so that the skeleton inside shows (slower to render with software OpenGL)."""
        self.xray = bool(on)
        if self.backend == "pyvista":
            self.mesh_actor.prop.opacity = 0.45 if self.xray else 1.0
        else:
            self.poly.set_alpha(0.35 if self.xray else 1.0)

    def update(self, animation=None, time: float | None = None, method: str | None = None, joint="keep", render_now: bool = True):
        """Skin the mesh for a new frame and write it into the existing scene; returns :attr:`timings`."""
        if animation is not None:
            self.animation = animation
        if time is not None:
            self.time = float(time)
        joint_changed = joint != "keep" and joint != self.joint
        if method is not None:
            # the rigid bind's colouring (joints, on the faces) differs from the weights'
            joint_changed = joint_changed or (method != self.method and "rigid" in (method, self.method))
            self.method = method
        if joint != "keep":
            self.joint = joint
        was_categorical = self.categorical
        self.categorical = self.method == "rigid" and self.joint is not None
        t0 = _time.perf_counter()
        frame = _frame_data(self.asset, self.animation, self.time, self.method, normals=self.backend == "pyvista")
        K, positions = frame[0], frame[1]
        t1 = _time.perf_counter()
        pts = np.concatenate(positions)
        jp, _ = skeleton_segments(self.asset, K)
        if self.backend == "pyvista":
            with render.RENDER_LOCK:
                if self.categorical != was_categorical or (self.categorical and joint_changed):
                    # on the OpenGL thread: the removed actor frees its buffers in the context that made them
                    render.gl_call(self._rebuild_pyvista_mesh)
                    joint_changed = False
                self._update_pyvista(pts, jp, frame, joint_changed, render_now)
        else:
            self.poly.set_verts(self._q(pts)[self._faces_mpl])
            if joint_changed:
                self._set_mpl_colors(_colors(self.asset, self.joint, self.method))
                if self.joint is not None and not self.title:
                    self.ax.set_title(self._default_title(), fontsize=10)
                if self._own_figure:  # the key follows: a legend of joints, or a colour bar of weights
                    for legend in list(self.figure.legends):
                        legend.remove()
                    for a in [a for a in self.figure.axes if a.get_label() == "<colorbar>"]:
                        a.remove()
                    add_key(self.figure, [self])
            if self.skeleton:
                for ln, (a, b) in zip(self.bone_artists, self._lines):
                    seg = self._q(jp[[a, b]])
                    ln.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
                j = self._q(jp)
                self.joint_artist._offsets3d = (j[:, 0], j[:, 1], j[:, 2])
            if render_now:
                self.figure.canvas.draw()
        t2 = _time.perf_counter()
        self.timings = {"skin": t1 - t0, "draw": t2 - t1}
        return self.timings

    def _update_pyvista(self, pts, jp, frame, joint_changed, render_now):
        # in place: the actor and its mapper stay; VTK only needs to hear that the points changed
        for poly, p in ((self.mesh, pts), (self.joints_poly, jp), (self.bones_poly, jp)):
            poly.points[:] = p
            poly.GetPoints().Modified()
            poly.Modified()
        normals = self.mesh.point_data["Normals"]
        normals[:] = np.concatenate(frame[2])
        self.mesh.GetPointData().GetNormals().Modified()
        if joint_changed and self.joint is not None and not self.categorical and "weight" in self.mesh.point_data:
            # a new array under the same name: the mapper finds it by name, the actor stays
            self.mesh.point_data.set_array(_colors(self.asset, self.joint, self.method), "weight")
            self.mesh.point_data.active_scalars_name = "weight"
            self.mesh.Modified()
            for bar in getattr(self.plotter, "scalar_bars", {}).values():
                bar.SetTitle(f"weight of\n{self._joint_name()}")
        if render_now:
            render.gl_call(self.plotter.render)

    def show(self, **kwargs):
        """Display the scene: the pyvista plotter (static PNG in CI, trame in JupyterLab) or the figure."""
        if self.backend == "pyvista":
            return render.show_plotter(self.plotter, **kwargs)
        return self.figure

    def screenshot(self) -> np.ndarray:
        """The current frame as an RGB image ``(h, w, 3)`` uint8."""
        if self.backend == "pyvista":
            return render.offscreen_image(self.plotter)
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        """Free the render window (pyvista); a matplotlib figure needs nothing."""
        if self.backend == "pyvista":
            self.plotter.close()


def show_skinned(asset: SkinnedAsset, animation=0, time: float = 0.0, method: str = "lbs", joint=None, **kwargs):
    """Show ``asset`` at one frame: pyvista where VTK renders off screen, else matplotlib (with a notice).

    Returns what the notebook should display: the pyvista view, or the matplotlib figure.
    """
    scene = SkinnedScene(asset, animation, time, method, joint, **kwargs)
    return scene.show()
