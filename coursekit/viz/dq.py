r"""Figures of chapters 08 and 09: complex and dual numbers, and the candy wrapper measured.

The candy-wrapper experiment (the two-bone tube twisted or bent, skinned with LBS and with DQS; the
middle ring's radius and the mesh's volume) is stated and computed in
:mod:`coursekit.skinning.measure`. Its names are re-exported here, so ``ck.viz.candy_measure`` keeps
working, with :func:`candy_tube` as its default asset. The ``plot_*`` functions draw those numbers with
matplotlib, :func:`show_candy` in 3D (pyvista where VTK can render off screen, else matplotlib), the
tube painted with stripes along it (:func:`candy_stripes`) so that a twist shows as a spiral.

Chapter 09's screw figures draw what :mod:`coursekit.skinning.compare` computes: the paths of body
points under ScLERP and under the normalized blend (:func:`plot_sclerp_dlb_paths`), and a real
character's elbow twisted, LBS against DQS (:func:`plot_limb_twist`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ShapeError
from ..numbers.finite_difference import finite_difference_errors
from ..skinning import measure as _measure
from ..skinning.measure import CandyMeasure, candy_skinned, joint_skin, mesh_volume, outward_faces

__all__ = [
    "candy_tube",
    "outward_faces",
    "mesh_volume",
    "joint_skin",
    "CandyMeasure",
    "candy_measure",
    "ring_twist_angles",
    "plot_candy_sweep",
    "draw_candy_sweep",
    "draw_candy_mark",
    "plot_bend_profile",
    "plot_twist_flip",
    "plot_candy_meshes",
    "candy_meshes_axes",
    "draw_candy_meshes",
    "show_candy",
    "plot_complex_rotation",
    "finite_difference_errors",
    "plot_dual_derivative",
    "candy_skinned",
    "candy_stripes",
    "plot_sclerp_dlb_paths",
    "plot_limb_twist",
]

# --------------------------------------------------------------------------------------------------
# the experiment
# --------------------------------------------------------------------------------------------------


def candy_tube(rings_per_bone: int = 16, segments: int = 32, falloff: float | None = None, radius: float = 0.5, length: float = 4.0):
    r"""The candy-wrapper cylinder: ``ck.data.tube`` with two bones, the joint at the middle.

    Parameters
    ----------
    rings_per_bone, segments : int
        Mesh resolution (finer meshes make the measured volumes closer to the smooth surface's).
    falloff : float, optional
        Blend width h of the weights in metres (default 0.3 of a bone's length, the tube's default).
    radius, length : float
        Metres.

    Returns
    -------
    SkinnedAsset
        Nodes ``bone_0`` (at x = 0), ``bone_1`` (at x = length/2) and the mesh node.
    """
    from ..data import tube  # layer 7

    return tube(bones=2, length=length, radius=radius, rings_per_bone=rings_per_bone, segments=segments, falloff=falloff)


def candy_measure(asset=None, degrees=_measure.CANDY_DEGREES, motion: str = "twist") -> CandyMeasure:
    """:func:`coursekit.skinning.measure.candy_measure` on ``asset``, by default :func:`candy_tube()`."""
    return _measure.candy_measure(candy_tube() if asset is None else asset, degrees, motion)


def ring_twist_angles(asset=None, degrees=_measure.TWIST_DEGREES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`coursekit.skinning.measure.ring_twist_angles` on ``asset``, by default :func:`candy_tube()`."""
    return _measure.ring_twist_angles(candy_tube() if asset is None else asset, degrees)


# --------------------------------------------------------------------------------------------------
# matplotlib figures
# --------------------------------------------------------------------------------------------------


def _plt():
    import matplotlib.pyplot as plt  # imported late: importing coursekit.viz stays cheap

    return plt


def plot_candy_sweep(measure: CandyMeasure | None = None, mark: float | None = None, fig=None):
    """Middle ring radius and mesh volume against the twist (or bend) angle, LBS against DQS.

    Parameters
    ----------
    measure : CandyMeasure, optional
        Default ``candy_measure()`` (twist 0..180 degrees).
    mark : float, optional
        Draw a vertical line at this angle (the widget's slider).
    fig : matplotlib Figure, optional
        Drawn into (cleared) instead of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        Its two axes are the radius and the volume panel (a widget draws this figure without ``mark``
        once and adds :func:`draw_candy_mark` to ``fig.axes`` in each frame).
    """
    plt = _plt()
    m = candy_measure() if measure is None else measure
    if fig is None:
        fig = plt.figure(figsize=(9, 3.4))
    else:
        fig.clear()
    axes = fig.subplots(1, 2)
    draw_candy_sweep(axes, m)
    fig.suptitle(f"Candy wrapper: {'twist' if m.motion == 'twist' else 'bend'}ing the child bone, LBS against DQS")
    fig.tight_layout()
    if mark is not None:
        draw_candy_mark(axes, mark)
    return fig


def draw_candy_sweep(axes, measure: CandyMeasure) -> list:
    """Draw the radius (``axes[0]``) and the volume (``axes[1]``) against the angle, LBS against DQS; the lines.

    Parameters
    ----------
    axes : (Axes, Axes)
    measure : CandyMeasure

    Returns
    -------
    list of matplotlib.lines.Line2D
    """
    m = measure
    ax1, ax2 = axes
    word = "twist" if m.motion == "twist" else "bend"
    lines = ax1.plot(m.degrees, m.lbs_radius, "C3-", label="LBS") + ax1.plot(m.degrees, m.dqs_radius, "C0-", label="DQS")
    if m.motion == "twist":
        lines += ax1.plot(m.degrees, np.abs(np.cos(np.radians(m.degrees) / 2)), "k:", label=r"$|\cos(\theta/2)|$")
    ax1.set_xlabel(f"{word} of the child bone (degrees)")
    # what lbs_radius measures: a twist's middle ring keeps its centre; a bend's joint ring is measured
    # by its least distance to the joint (the elbow caving in), as the app's readout says
    ax1.set_ylabel("middle ring radius / rest radius" if m.motion == "twist" else "joint ring: least distance\nto the joint / rest radius")
    ax1.set_ylim(-0.05, 1.2)
    ax1.legend(loc="lower left")
    lines += ax2.plot(m.degrees, m.lbs_volume, "C3-", label="LBS") + ax2.plot(m.degrees, m.dqs_volume, "C0-", label="DQS")
    ax2.set_xlabel(f"{word} of the child bone (degrees)")
    ax2.set_ylabel("volume / rest volume")
    ax2.set_ylim(min(0.0, float(np.nanmin(m.lbs_volume))) - 0.05, 1.2)
    ax2.legend(loc="lower left")
    for ax in axes:
        ax.grid(alpha=0.3)
    return lines


def draw_candy_mark(axes, degrees: float, gaps=None) -> list:
    """A vertical line at ``degrees`` in each of ``axes`` (the slider's angle on :func:`plot_candy_sweep`); the lines.

    Parameters
    ----------
    axes : sequence of Axes
    degrees : float
    gaps : sequence of sequences of (float, float, float, float), optional
        Per axes, boxes ``(x0, x1, y0, y1)`` that the line passes behind: ``x0, x1`` in data units,
        ``y0, y1`` in axes fractions. Where ``x0 <= degrees <= x1`` the line leaves out ``[y0, y1]``.
        A widget that draws the line over a cached figure, whose legends and spines are already
        drawn, passes their boxes so that the line stays behind them; a figure drawn in one go has no
        need to (its legends and spines are drawn after the line).

    Returns
    -------
    list of matplotlib.lines.Line2D
        One per axes, or more where a gap splits the line.

    Raises
    ------
    ShapeError
        If ``gaps`` does not give one list of boxes per axes.
    """
    gaps = [()] * len(axes) if gaps is None else gaps
    if len(gaps) != len(axes):
        raise ShapeError(f"draw_candy_mark: {len(gaps)} lists of gaps for {len(axes)} axes; give one list (maybe empty) per axes")
    lines = []
    for ax, boxes in zip(axes, gaps, strict=True):
        spans = sorted((y0, y1) for x0, x1, y0, y1 in boxes if x0 <= degrees <= x1)
        start = 0.0
        for y0, y1 in [*spans, (1.0, 1.0)]:
            if y0 > start:
                lines.append(ax.axvline(degrees, ymin=start, ymax=min(y0, 1.0), color="0.5", lw=1))
            start = max(start, y1)
    return lines


def plot_bend_profile(measure: CandyMeasure | None = None, fig=None):
    """Least and greatest distance of the outer half of the surface to the bent skeleton: LBS caves in, DQS bulges.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    m = candy_measure(degrees=np.linspace(0, 120, 25), motion="bend") if measure is None else measure
    fig = plt.figure(figsize=(5.5, 3.4)) if fig is None else fig
    fig.clear()
    ax = fig.subplots()
    ax.plot(m.degrees, m.lbs_min, "C3--", label="LBS, least")
    ax.plot(m.degrees, m.lbs_max, "C3-", label="LBS, greatest")
    ax.plot(m.degrees, m.dqs_min, "C0--", label="DQS, least")
    ax.plot(m.degrees, m.dqs_max, "C0-", label="DQS, greatest")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("bend of the child bone (degrees)")
    ax.set_ylabel("outer side: distance to skeleton / r")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Bending: collapse (LBS) and bulge (DQS)")
    fig.tight_layout()
    return fig


def plot_twist_flip(asset=None, fig=None):
    """The middle ring's turn against the child's twist, 0..360 degrees: DQS flips the short way at 180.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    deg, la, da = ring_twist_angles(asset)
    jump = np.r_[False, np.abs(np.diff(da)) > 90]  # break the line where the mesh flips
    da_line = np.where(jump, np.nan, da)
    fig = plt.figure(figsize=(5.5, 3.4)) if fig is None else fig
    fig.clear()
    ax = fig.subplots()
    ax.plot(deg, da_line, "C0-", lw=1.5)
    ax.plot(deg, da, "C0o", ms=3, label="DQS")
    ax.plot(deg, la, "o", color="C3", mfc="none", ms=7, label="LBS (same turn, but its radius shrinks to 0 at 180)")
    ax.plot(deg, deg / 2, "k:", label=r"$\theta/2$ (the long way)")
    ax.axvline(180, color="0.5", lw=1)
    ax.set_xlabel("twist of the child bone (degrees)")
    ax.set_ylabel("turn of the middle ring (degrees)")
    ax.set_xticks(np.arange(0, 361, 60))
    ax.set_yticks(np.arange(-180, 181, 60))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("Past 180 degrees DQS takes the short way round")
    fig.tight_layout()
    return fig


#: The two paints of the candy stripes (a red and an off-white), as RGB in [0, 1].
STRIPE_COLOURS = np.array([[0.80, 0.16, 0.18], [0.96, 0.94, 0.88]])


def candy_stripes(points, faces, origin=(0.0, 0.0, 0.0), axis=(1.0, 0.0, 0.0), bands: int = 8) -> np.ndarray:
    r"""Which stripe each face is painted with: bands running along ``axis``, by the angle about it in the rest pose.

    A face's stripe is :math:`\lfloor b\,(\phi + \pi)/2\pi\rfloor \bmod 2` with :math:`\phi` the angle of its
    rest-pose centroid about the line through ``origin`` along ``axis``. Straight stripes along a tube
    become helices when it twists, so the twist and where it happens are visible in a still picture.

    Parameters
    ----------
    points : (v, 3) float
        Rest-pose positions.
    faces : (f, 3) int
    origin, axis : (3,) float
        The line the stripes run along.
    bands : int
        Number of stripes around (even, so that they alternate all the way round).

    Returns
    -------
    stripe : (f,) int
        0 or 1, an index into :data:`STRIPE_COLOURS`.
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    u = np.cross(a, [0.0, 0.0, 1.0] if abs(a[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    c = np.asarray(points, dtype=float)[np.asarray(faces)].mean(axis=1) - np.asarray(origin, dtype=float)
    phi = np.arctan2(c @ v, c @ u)
    return (np.floor(bands * (phi + np.pi) / (2 * np.pi)).astype(int) % bands) % 2


def _shaded(X, F, stripe, light=(0.3, -0.6, 0.75)):
    """Face colours: the stripe paint, darkened by a headlight (matplotlib's trisurf shading ignores face colours)."""
    n = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    lam = np.abs(n @ (np.asarray(light) / np.linalg.norm(light)))
    return np.c_[STRIPE_COLOURS[stripe] * (0.45 + 0.55 * lam)[:, None], np.ones(len(F))]


def _sub_triangles(n: int) -> np.ndarray:
    """Barycentric corners of the n*n triangles that split a triangle n ways along each edge, (n*n, 3, 3)."""
    tris = []
    for i in range(n):
        for j in range(n - i):
            a, b, c = (i, j), (i + 1, j), (i, j + 1)
            tris.append([a, b, c])
            if j < n - i - 1:
                tris.append([(i + 1, j), (i + 1, j + 1), (i, j + 1)])
    ij = np.array(tris, dtype=float) / n
    return np.concatenate([1.0 - ij.sum(axis=2, keepdims=True), ij], axis=2)


def _draw_striped(ax, X, F, rest, stripe_of, title, lo, hi, view=(20, -70), split: int = 1, zoom: float = 1.0):
    """Draw a striped mesh in 3D axes (y and z swapped so that +y is up on the page); equal aspect in [lo, hi].

    ``split`` > 1 cuts each face into split**2 flat pieces, coloured by their own rest-pose centroid:
    a finer paint on the same (flat) geometry, as a texture would be, for coarse meshes.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    bary = _sub_triangles(split)
    polys = np.einsum("mkc,fcd->fmkd", bary, X[F]).reshape(-1, 3, 3)[..., [0, 2, 1]]
    rest_polys = np.einsum("mkc,fcd->fmkd", bary, rest[F]).reshape(-1, 3, 3)
    stripe = stripe_of(rest_polys.reshape(-1, 3), np.arange(len(rest_polys) * 3).reshape(-1, 3))
    flat = polys.reshape(-1, 3)
    tri = np.arange(len(flat)).reshape(-1, 3)
    poly = Poly3DCollection(polys, facecolors=_shaded(flat, tri, stripe),
                            edgecolors=(0, 0, 0, 0.15 if split == 1 else 0.0), linewidths=0.2)
    ax.add_collection3d(poly)
    lo, hi = np.asarray(lo)[[0, 2, 1]], np.asarray(hi)[[0, 2, 1]]
    for setlim, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, hi):
        setlim(a, b)
    ax.set_box_aspect(tuple(hi - lo), zoom=zoom)
    ax.view_init(elev=view[0], azim=view[1])
    ax.set_axis_off()
    ax.set_title(title)
    return poly


def _draw_striped_flat(ax, X, F, rest, stripe_of, title, elev: float = 20.0, split: int = 1):
    """Draw a striped mesh seen along -z after tilting it by ``elev`` degrees about x, into 2D axes.

    An orthographic view drawn back to front (the painter's algorithm) in ordinary axes: equal aspect
    and the full width of the axes, which matplotlib's 3D axes do not give a long, thin limb.
    """
    from matplotlib.collections import PolyCollection

    c, s_ = math.cos(math.radians(elev)), math.sin(math.radians(elev))
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])
    bary = _sub_triangles(split)
    polys = np.einsum("mkc,fcd->fmkd", bary, (X @ tilt.T)[F]).reshape(-1, 3, 3)
    rest_polys = np.einsum("mkc,fcd->fmkd", bary, rest[F]).reshape(-1, 3, 3)
    tri = np.arange(len(polys) * 3).reshape(-1, 3)
    stripe = stripe_of(rest_polys.reshape(-1, 3), tri)
    colours = _shaded(polys.reshape(-1, 3), tri, stripe, light=(0.3, 0.6, 0.75))
    order = np.argsort(polys[:, :, 2].mean(axis=1))  # far first: +z points at the viewer
    ax.add_collection(PolyCollection(polys[order, :, :2], facecolors=colours[order], edgecolors=colours[order], linewidths=0.3))
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)


def plot_candy_meshes(degrees: float = 180.0, motion: str = "twist", asset=None, fig=None):
    """The striped cylinder skinned with LBS and with DQS side by side, drawn with matplotlib (3D axes).

    The stripes run along the tube in the rest pose (:func:`candy_stripes`): a twist turns them into
    spirals, and under LBS the spirals pinch together where the tube collapses.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    fig = plt.figure(figsize=(9, 3.6)) if fig is None else fig
    draw_candy_meshes(candy_meshes_axes(fig), degrees, motion, asset)
    return fig


def candy_meshes_axes(fig) -> list:
    """The two empty 3D panels of :func:`plot_candy_meshes`, side by side in ``fig`` (cleared); the axes."""
    fig.clear()
    axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.92, wspace=0.0)
    return axes


def draw_candy_meshes(axes, degrees: float = 180.0, motion: str = "twist", asset=None) -> list:
    """Draw the striped cylinder skinned with LBS into ``axes[0]`` and with DQS into ``axes[1]`` (3D axes); the meshes.

    Both axes get the same limits, the two meshes' bounding box, and a title naming the method and the angle.

    Returns
    -------
    list of mpl_toolkits.mplot3d.art3d.Poly3DCollection
    """
    asset = candy_tube(rings_per_bone=8, segments=24) if asset is None else asset
    L, D, F = candy_skinned(asset, degrees, motion)
    rest = np.asarray(asset.primitives[0].positions, dtype=float)
    both = np.vstack([L, D])
    lo, hi = both.min(axis=0) - 0.05, both.max(axis=0) + 0.05
    return [_draw_striped(ax, X, F, rest, candy_stripes, f"{name}, {motion} {degrees:.0f}°", lo, hi)
            for ax, X, name in zip(axes, (L, D), ("LBS", "DQS"), strict=True)]


def show_candy(degrees: float = 180.0, motion: str = "twist", asset=None, window_size=(900, 360), show: bool = True):
    """The striped cylinder, LBS (left) and DQS (right), in 3D: pyvista where VTK renders, else matplotlib.

    Parameters
    ----------
    show : bool
        Show the pyvista scene now (in a notebook: with :func:`coursekit.viz.render.jupyter_backend`,
        a PNG in CI, interactive in JupyterLab) and return what ``Plotter.show`` returns; ``False``
        returns the plotter unshown.

    Returns
    -------
    the shown view, pyvista.Plotter or matplotlib.figure.Figure
    """
    from . import render

    pv = render.pyvista()
    asset = candy_tube(rings_per_bone=8, segments=24) if asset is None else asset
    if pv is None:
        render.notice()
        return plot_candy_meshes(degrees, motion, asset)
    L, D, F = candy_skinned(asset, degrees, motion)
    stripe = candy_stripes(asset.primitives[0].positions, F)
    faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
    pl = pv.Plotter(shape=(1, 2), window_size=list(window_size), off_screen=True)
    for k, (X, name) in enumerate(((L, "LBS"), (D, "DQS"))):
        pl.subplot(0, k)
        mesh = pv.PolyData(X, faces)
        mesh.cell_data["colour"] = (STRIPE_COLOURS[stripe] * 255).astype(np.uint8)
        pl.add_mesh(mesh, scalars="colour", rgb=True, show_edges=True, edge_color="gray", line_width=0.5)
        pl.add_text(f"{name}, {motion} {degrees:.0f} deg", font_size=10)
        # the view direction stays; the distance fits both meshes (a tube bent 90 degrees rises out of the
        # rest pose's frame), the same in both panels
        pl.camera_position = [(2.0, 3.5, 7.5), (2.0, 0.4, 0.0), (0, 1, 0)]
        both = np.vstack([L, D])
        pl.reset_camera(bounds=np.column_stack([both.min(axis=0), both.max(axis=0)]).ravel().tolist())
    pl.link_views()
    if not show:
        return pl
    return render.show_plotter(pl)


# --------------------------------------------------------------------------------------------------
# chapter 09: screw motion, and a real elbow
# --------------------------------------------------------------------------------------------------

#: Corners of the small box drawn as "the body" in the ScLERP figure, in the body's own frame, and its edges.
_BOX = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 0.3) for z in (0.0, 0.2)])
_BOX_EDGES = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]


def plot_sclerp_dlb_paths(a=None, b=None, points=None, steps: int = 61, fig=None):
    r"""Paths of a body's points from pose ``a`` to pose ``b``: ScLERP (one screw) against the normalized linear blend.

    Left: the body (a box) at both ends, each corner's ScLERP path (solid, a helix about the screw axis,
    drawn in grey) and its DLB path (dashed). Right: how far apart the two paths are, :math:`|x_{\mathrm{ScLERP}}(t) - x_{\mathrm{DLB}}(t)|`,
    for each point against t; zero at both ends and at :math:`t = \tfrac12`.

    Parameters
    ----------
    a, b : (8,) float, optional
        Unit dual quaternions; default :func:`coursekit.skinning.compare.example_bones`.
    points : (p, 3) float, optional
        Points of the body in its own frame; default the corners of a 1 x 0.3 x 0.2 box.
    steps : int
        Samples of t in [0, 1].

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..skinning import compare
    from ..transforms import dq_multiply, dq_quaternion_conjugate, dq_screw_parameters

    plt = _plt()
    if a is None or b is None:
        a, b = compare.example_bones()
    box = points is None
    x = _BOX if box else np.asarray(points, dtype=float)
    t = np.linspace(0.0, 1.0, steps)
    sc, dl = compare.blend_paths(a, b, x, t)
    world = dq_screw_parameters(dq_multiply(b, dq_quaternion_conjugate(a)))  # the screw that carries a to b, in world
    fig = plt.figure(figsize=(10, 4.4)) if fig is None else fig
    fig.clear()
    grid = fig.add_gridspec(1, 2, width_ratios=(1.25, 1.0))
    ax = fig.add_subplot(grid[0], projection="3d")
    for k in range(len(x)):
        c = f"C{k % 10}"
        ax.plot(*sc[:, k].T, "-", color=c, lw=1.6, label="ScLERP (a colour per corner)" if k == 0 else None)
        ax.plot(*dl[:, k].T, "--", color="k", lw=1.0, label="DLB (normalized blend)" if k == 0 else None)
    if box:
        for end, style in ((0, "-"), (-1, "-")):
            for i, j in _BOX_EDGES:
                ax.plot(*sc[end, [i, j]].T, style, color="0.35", lw=2.2)
        ax.text(*sc[0, 0], "  a", fontsize=10)
        ax.text(*sc[-1, 0], "  b", fontsize=10)
    allp = np.vstack([sc.reshape(-1, 3), dl.reshape(-1, 3)])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float((hi - lo).max()) + 0.1
    # the screw axis: the line through the point closest to the box's centre, clipped to the box of the plot
    p0 = world.point + ((centre - world.point) @ world.axis) * world.axis
    line = p0 + np.outer([-half, half], world.axis)
    ax.plot(*line.T, ":", color="C3", lw=2, label="screw axis")
    for setlim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setlim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x", labelpad=-6)
    ax.set_ylabel("y", labelpad=-6)
    ax.set_zlabel("z", labelpad=-6)
    ax.tick_params(labelsize=7, pad=-2)
    ax.view_init(elev=22, azim=-58)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, 1.02))
    ax.set_title(f"{math.degrees(float(world.angle)):.0f}° about the axis, slide {float(world.slide):.2f}", fontsize=10)
    ax2 = fig.add_subplot(grid[1])
    dev = np.linalg.norm(sc - dl, axis=2)
    for k in range(len(x)):
        ax2.plot(t, dev[:, k], color=f"C{k % 10}", lw=1.4)
    ax2.axvline(0.5, color="0.5", lw=0.8, ls=":")
    ax2.set_xlabel("t (weight of b)")
    ax2.set_ylabel("|ScLERP - DLB| of each corner")
    ax2.set_title(f"largest gap {dev.max():.3f} (the body's size is 1)", fontsize=10)
    ax2.grid(alpha=0.3)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.13, top=0.9, wspace=0.15)
    return fig


def _limb_frame(limb):
    """Coordinates with x along the twisted bone (from the joint) and y as close to world up as possible."""
    a = limb.child - limb.joint
    a = a / np.linalg.norm(a)
    up = np.array([0.0, 1.0, 0.0]) - a[1] * a
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([0.0, 0.0, 1.0])
    return np.stack([a, up, np.cross(a, up)])


def plot_limb_twist(degrees: float = 135.0, asset=None, joint=None, fig=None):
    r"""A character's elbow twisted by ``degrees`` about the forearm: base pose, LBS and DQS, the arm painted with stripes.

    The asset defaults to ``ck.data.load("CesiumMan")`` (coursekit's own character where the real one is
    not on this machine: the loader prints one line saying so). The stripes run along the forearm in the
    base pose (:func:`candy_stripes` about the bone), so the twist winds them into spirals; where the
    forearm's weight blends with the upper arm's, LBS pinches the arm and DQS keeps its girth.

    Parameters
    ----------
    degrees : float
        Twist about the bone (degrees).
    asset : SkinnedAsset, optional
    joint : str or int, optional
        The joint twisted (default :func:`coursekit.skinning.compare.limb_joint`: the right elbow).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..skinning import compare

    plt = _plt()
    if asset is None:
        from ..data import load  # layer 7

        asset = load("CesiumMan")
    limb = compare.twisted_limb(asset, degrees, joint)
    h = asset.hierarchy
    j = h.index(compare.limb_joint(asset) if joint is None else joint)
    bone = float(np.linalg.norm(limb.child - limb.joint))
    # the arm around the joint: vertices the joint or its parent moves, within 1.6 bones of the joint
    parent_w = compare.twisted_limb(asset, 0.0, h.parent(j)).weight if h.parent(j) >= 0 else 0.0
    frame = _limb_frame(limb)
    rel = (limb.rest - limb.joint) @ frame.T  # x along the bone
    near = (rel[:, 0] > -0.8 * bone) & (rel[:, 0] < 0.9 * bone) & (np.linalg.norm(rel[:, 1:], axis=1) < 0.6 * bone)
    keep = near & ((limb.weight + parent_w) > 0.5)
    F = limb.faces[keep[limb.faces].all(axis=1)]

    def stripes_local(P, T):  # in the bone's frame the bone runs along x from the origin
        return candy_stripes(P, T, bands=10)

    views = [(limb.rest, "base pose"), (limb.lbs, f"LBS, twist {degrees:.0f}°"), (limb.dqs, f"DQS, twist {degrees:.0f}°")]
    local = [(X - limb.joint) @ frame.T for X, _ in views]
    fig = plt.figure(figsize=(8, 7)) if fig is None else fig
    fig.clear()
    axs = fig.subplots(3, 1, sharex=True, sharey=True)
    for ax, X, (_, title) in zip(axs, local, views, strict=True):
        _draw_striped_flat(ax, X, F, local[0], stripes_local, title, elev=20.0, split=6)
        ax.axvline(0.0, color="0.3", lw=0.8, ls=":")  # the joint: the bone runs along +x from it
    top = axs[0]
    y = top.get_ylim()[1]
    top.text(0.0, y, "joint ", ha="right", va="top", fontsize=8, color="0.3")
    top.text(0.0, y, " child bone →", ha="left", va="top", fontsize=8, color="0.3")
    what = (f"the elbow ({h.names[j]})" if joint is None else f"joint {h.names[j]}")  # the default is an elbow by name
    fig.suptitle(f"{asset.name}: {what} turned {degrees:.0f}° about its bone (arm near the joint)", fontsize=10)
    if asset.attribution:
        fig.text(0.01, 0.01, asset.attribution, fontsize=7, color="0.4")
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.04, top=0.9, hspace=0.25)
    return fig


def plot_complex_rotation(angle: float = math.pi / 3, points=None, fig=None):
    r"""Multiplying by :math:`\cos\theta + i\sin\theta` rotates the plane by :math:`\theta`: a small polygon before and after.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..numbers import Complex

    plt = _plt()
    pts = np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 0.5], [1.5, 1.0], [1.0, 0.5]]) if points is None else np.asarray(points, float)
    z = Complex.from_polar(1.0, angle)
    moved = np.array([z.rotate(p) for p in pts])
    fig = plt.figure(figsize=(4.2, 4.2)) if fig is None else fig
    fig.clear()
    ax = fig.subplots()
    for P, c, lab in ((pts, "C0", "A"), (moved, "C1", rf"$A\,(\cos\theta + i\sin\theta)$, $\theta$ = {math.degrees(angle):.0f}°")):
        ax.fill(P[:, 0], P[:, 1], color=c, alpha=0.35, label=lab)
        ax.plot(*np.vstack([P, P[:1]]).T, color=c)
    t = np.linspace(0, angle, 30)
    ax.plot(1.2 * np.cos(t), 1.2 * np.sin(t), "k:", lw=1)
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axvline(0, color="0.6", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlim(-2.3, 2.3)
    ax.set_ylim(-0.6, 2.4)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def plot_dual_derivative(f, x: float, label: str = "f", fig=None):
    r"""How far finite differences are from the dual-number derivative, against the step h.

    The errors plotted are measured against the dual-number derivative of ``f``, which is the reference
    here (exact up to rounding in every operation, no step): its own line is the rounding level
    :math:`\varepsilon\,|f'(x)|`, marked as a level, not as a measurement. The lesson's figure
    (:func:`coursekit.viz.derivatives.plot_derivative_errors`) measures all three against a closed form.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    h, fwd, cen, exact = finite_difference_errors(f, x)
    fig = plt.figure(figsize=(5.5, 3.6)) if fig is None else fig
    fig.clear()
    ax = fig.subplots()
    tiny = 1e-17  # an error of exactly 0 cannot sit on a log axis
    ax.loglog(h, np.maximum(fwd, tiny), "C3o-", ms=3, label="forward (f(x+h) - f(x)) / h")
    ax.loglog(h, np.maximum(cen, tiny), "C2s-", ms=3, label="central (f(x+h) - f(x-h)) / 2h")
    ax.axhline(np.finfo(float).eps * max(abs(exact), 1.0), color="C0", lw=1.2, ls=":",
               label="dual number = the reference; its rounding level eps |f'|")
    ax.set_xlabel("step h")
    ax.set_ylabel(f"|error| of {label}'(x) at x = {x:g}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

