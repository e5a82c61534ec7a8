r"""Figures of skeletons, poses and matrices (chapters 03, 04, and later ones that draw a skeleton).

All figures are ``matplotlib.figure.Figure`` objects made without pyplot: a notebook shows a returned
figure once (no duplicate from pyplot's figure list), and a widget can render one to PNG bytes with
:func:`coursekit.viz.figure.figure_png`. Skeletons are drawn in orthographic views, which read better than perspective:

- ``"front"``: x to the right, y up (the humanoid faces the viewer);
- ``"side"``: z to the right, y up (the character's front to the right);
- ``"top"``: x to the right, z down the page;
- ``"3d"``: an orthographic 3D axes.

The base pose is drawn grey and dashed, the current pose in colour, so "base pose to current pose"
is one picture.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import ShapeError
from ..hierarchy import Hierarchy, Pose, combine, forward_kinematics
from ..skinning.measure import identity_deviation
from .affine_image import draw_affine_image
from .figure import Figure

__all__ = [
    "VIEWS",
    "setup_view",
    "joint_positions",
    "draw_skeleton",
    "plot_skeleton",
    "plot_key_poses",
    "plot_combine_modes",
    "plot_matrices",
    "draw_matrix",
    "plot_identity_deviation",
    "identity_deviation",  # computed in coursekit.skinning.measure, re-exported for ck.viz.identity_deviation
]

VIEWS = {"front": (0, 1, "x", "y"), "side": (2, 1, "z", "y"), "top": (0, 2, "x", "z"), "xy": (0, 1, "x", "y")}
BASE_STYLE = dict(color="0.6", linestyle="--", linewidth=1.5, marker="o", markersize=4, zorder=1)
CURRENT_COLOR = "tab:blue"
#: A joint frame's x, y and z axes (red, green, blue, as in every 3D tool).
FRAME_COLORS = ("#e41a1c", "#2ca02c", "#1f3fff")
OTHER_COLOR = "tab:orange"


def _world(hierarchy: Hierarchy, pose_or_world) -> np.ndarray:
    if isinstance(pose_or_world, Pose):
        return forward_kinematics(hierarchy, pose_or_world)
    w = np.asarray(pose_or_world, dtype=float)
    if w.shape != (len(hierarchy), 4, 4):
        raise ShapeError(f"world: expected a Pose or ({len(hierarchy)}, 4, 4) world matrices, got shape {w.shape}")
    return w


def joint_positions(hierarchy: Hierarchy, pose_or_world) -> np.ndarray:
    """World positions of the joints, the translation column of each world matrix.

    Parameters
    ----------
    hierarchy : Hierarchy
    pose_or_world : Pose or (n, 4, 4) float
        Local poses (forward kinematics is solved here) or world matrices K.

    Returns
    -------
    positions : (n, 3) float
    """
    return _world(hierarchy, pose_or_world)[:, :3, 3].copy()


def draw_skeleton(
    ax,
    hierarchy: Hierarchy,
    pose_or_world,
    view: str = "front",
    *,
    color: str = CURRENT_COLOR,
    linestyle: str = "-",
    linewidth: float = 2.5,
    alpha: float = 1.0,
    label: str | None = None,
    names: bool | Sequence[str] = False,
    frames: bool = False,
    frame_scale: float | None = None,
    zorder: int = 2,
    markersize: float = 5,
) -> list:
    """Draw bones (parent joint to child joint) and joints into an existing axes; returns the artists added.

    Parameters
    ----------
    ax : matplotlib Axes (a 3D axes for ``view="3d"``)
    hierarchy : Hierarchy
    pose_or_world : Pose or (n, 4, 4) float
    view : {"front", "side", "top", "xy", "3d"}
    names : bool or sequence of str
        Label every joint (True) or the listed ones.
    frames : bool
        Draw each joint's local axes (x red, y green, z blue) of length ``frame_scale``, each ending
        in a dot (an axis pointing out of a 2D view is that dot at the joint).
    frame_scale : float, optional
        Length of the frame axes in the pose's units; default 0.09 of the skeleton's largest extent.

    Returns
    -------
    list of matplotlib artists
        The lines (bones, joints, frame axes) and joint labels, in drawing order.
    """
    world = _world(hierarchy, pose_or_world)
    p = world[:, :3, 3]
    if view == "3d":
        # matplotlib's 3D y axis is depth: show the course's y (up) as the plot's vertical axis.
        proj = lambda v: (v[..., 0], v[..., 2], v[..., 1])  # noqa: E731
    else:
        if view not in VIEWS:
            raise ShapeError(f"view: {view!r} is not one of {', '.join([*VIEWS, '3d'])}")
        i, j, _, _ = VIEWS[view]
        proj = lambda v: (v[..., i], v[..., j])  # noqa: E731
    # One line per kind (bones, joints, each frame axis), segments split by NaN: far faster to draw
    # than a line per bone.
    children = np.flatnonzero(hierarchy.parents >= 0)
    gap = np.full((len(children), 1, 3), np.nan)
    bones = np.concatenate([p[hierarchy.parents[children]][:, None], p[children][:, None], gap], axis=1).reshape(-1, 3)
    artists: list = []
    if len(children):
        artists += ax.plot(*proj(bones), color=color, linestyle=linestyle, linewidth=linewidth, alpha=alpha,
                           label=label, zorder=zorder, solid_capstyle="round")
    artists += ax.plot(*proj(p), linestyle="none", marker="o", markersize=markersize, color=color, alpha=alpha,
                       zorder=zorder + 1, label=None if len(children) else label)
    if frames:
        # One line per axis, drawn over the bones (a bone runs along its joint's x axis and would hide
        # it), with a dot at each tip: an axis that points out of a 2D view (z in "front") shrinks to
        # that dot at the joint, so it is still seen.
        if frame_scale is None:
            extent = float(np.ptp(p, axis=0).max()) if len(p) > 1 else 1.0
            frame_scale = 0.09 * (extent if extent > 0 else 1.0)
        gap = np.full((len(p), 1, 3), np.nan)
        for axis, col in enumerate(FRAME_COLORS):
            tips = p + frame_scale * world[:, :3, axis]
            seg = np.concatenate([p[:, None], tips[:, None], gap], axis=1).reshape(-1, 3)
            artists += ax.plot(*proj(seg), color=col, linewidth=1.8, alpha=alpha, zorder=zorder + 2 + 0.1 * axis,
                               marker="o", markersize=3.2, markevery=slice(1, None, 3), solid_capstyle="butt")
    if names:
        wanted = hierarchy.names if names is True else tuple(names)
        for k, name in enumerate(hierarchy.names):
            if name in wanted:
                # under the joint, dark on a pale box: in the bone's colour and on the bone it could not be read,
                # and centred it stays inside a figure whose last joint is at its edge
                style = dict(fontsize=7, color="0.15", alpha=alpha, zorder=zorder + 3,
                             bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none", alpha=0.75))
                if view == "3d":  # an annotation's offset is 2D; mplot3d places text at a 3D point
                    artists.append(ax.text(*proj(p[k]), " " + name, **style))
                else:
                    artists.append(ax.annotate(name, proj(p[k]), xytext=(0, -5), textcoords="offset points",
                                               ha="center", va="top", **style))
    return artists


def setup_view(ax, view: str, points: np.ndarray, pad: float = 0.15) -> None:
    """Limits, labels and equal aspect of an Axes showing ``points`` from ``view`` (a key of VIEWS, or "3d")."""
    if view == "3d":
        ax.set_proj_type("ortho")
        lo, hi = points.min(axis=0), points.max(axis=0)
        c, r = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.5) + pad
        ax.set_xlim(c[0] - r, c[0] + r)
        # plot axes (x, z, y) would be left-handed, a mirror image: run the z axis the other way
        ax.set_ylim(c[2] + r, c[2] - r)
        ax.set_zlim(c[1] - r, c[1] + r)
        # three ticks per axis, small and pulled in: matplotlib's default crowds the corners, where the
        # x and z tick labels of a small panel run into each other
        from matplotlib.ticker import MaxNLocator

        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(3))
        ax.tick_params(labelsize=7, pad=0)
        for set_label, name in ((ax.set_xlabel, "x"), (ax.set_ylabel, "z"), (ax.set_zlabel, "y")):
            set_label(name, labelpad=-4)
        return
    i, j, a, b = VIEWS[view]
    lo, hi = points[:, [i, j]].min(axis=0), points[:, [i, j]].max(axis=0)
    c, r = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.3) + pad
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    if view == "top":
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.grid(True, linewidth=0.4, alpha=0.5)


def plot_skeleton(
    hierarchy: Hierarchy,
    pose: Pose | np.ndarray,
    base_pose: Pose | np.ndarray | None = None,
    views: Sequence[str] | str = ("front",),
    *,
    frames: bool = False,
    names: bool | Sequence[str] = False,
    title: str | None = None,
    label: str = "current pose",
    size: float = 3.6,
) -> Figure:
    """A skeleton in a pose, with its base pose overlaid (grey, dashed) when given.

    Parameters
    ----------
    hierarchy : Hierarchy
    pose : Pose or (n, 4, 4) float
        The current local poses, or world matrices K.
    base_pose : Pose or (n, 4, 4) float, optional
        Drawn underneath for comparison.
    views : str or sequence of str
        One axes per view (see the module docstring).
    frames, names
        As in :func:`draw_skeleton`, applied to the current pose.

    Returns
    -------
    Figure
    """
    views = (views,) if isinstance(views, str) else tuple(views)
    fig = Figure(figsize=(size * len(views) + 0.4, size + 0.4), layout="constrained")
    pts = [joint_positions(hierarchy, pose)]
    if base_pose is not None:
        pts.append(joint_positions(hierarchy, base_pose))
    allp = np.concatenate(pts)
    for k, view in enumerate(views):
        ax = fig.add_subplot(1, len(views), k + 1, projection="3d" if view == "3d" else None)
        if base_pose is not None:
            draw_skeleton(ax, hierarchy, base_pose, view, label="base pose", linewidth=BASE_STYLE["linewidth"],
                          color=BASE_STYLE["color"], linestyle="--", zorder=1, markersize=4)
        draw_skeleton(ax, hierarchy, pose, view, label=label, frames=frames, names=names)
        setup_view(ax, view, allp)
        if len(views) > 1 or not title:  # one view under a title needs no second title
            ax.set_title(view)
        if k == 0 and base_pose is not None:
            ax.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def plot_key_poses(skeleton, keys: Sequence[str] | None = None, view: str = "front", mode: str = "concatenate",
                   size: float = 2.6, frames: bool = True) -> Figure:
    """Small multiples: the base pose, then each key pose (delta combined with the base pose).

    Parameters
    ----------
    skeleton : coursekit.data.Skeleton
    keys : sequence of str, optional
        Key pose names, default all.
    view : str
    mode : {"concatenate", "add"}
    frames : bool
        Draw each joint's local frame (x red, y green, z blue) on every pose.

    Returns
    -------
    Figure
    """
    keys = list(skeleton.key_poses) if keys is None else list(keys)
    poses = [("base pose", skeleton.base_pose)] + [(k, skeleton.pose(k, mode)) for k in keys]
    h = skeleton.hierarchy
    allp = np.concatenate([joint_positions(h, p) for _, p in poses])
    fig = Figure(figsize=(size * len(poses), size + 0.3), layout="constrained")
    for k, (name, pose) in enumerate(poses):
        ax = fig.add_subplot(1, len(poses), k + 1, projection="3d" if view == "3d" else None)
        if k:
            draw_skeleton(ax, h, skeleton.base_pose, view, color="0.75", linestyle="--", linewidth=1.2,
                          zorder=1, markersize=3)
        draw_skeleton(ax, h, pose, view, color="0.3" if k == 0 else CURRENT_COLOR, frames=frames,
                      frame_scale=0.07 * float(np.ptp(allp, axis=0).max()))
        setup_view(ax, view, allp)
        ax.set_title(name, fontsize=10)
    return fig


def plot_combine_modes(hierarchy: Hierarchy, base: Pose, delta: Pose, view: str = "front",
                       names: bool | Sequence[str] = True, title: str | None = None, frames: bool = True) -> Figure:
    """The base pose and the two meanings of combine(base, delta) overlaid: concatenate and add.

    Where the two coloured skeletons coincide, the modes agree; they part where the delta translates
    (or is applied under) a joint whose base pose rotates or scales. With ``frames`` the base pose's
    joint frames are drawn: *concatenate* moves a joint along its own base-pose axes, *add* along
    its parent's.

    Returns
    -------
    Figure
    """
    cat = combine(base, delta, "concatenate")
    add = combine(base, delta, "add")
    fig = Figure(figsize=(5.2, 4.2), layout="constrained")
    ax = fig.add_subplot(1, 1, 1, projection="3d" if view == "3d" else None)
    draw_skeleton(ax, hierarchy, base, view, label="base pose", color="0.6", linestyle="--", linewidth=1.5,
                  zorder=1, markersize=4, frames=frames)
    draw_skeleton(ax, hierarchy, add, view, label="combine: add", color=OTHER_COLOR, linewidth=4, alpha=0.6)
    draw_skeleton(ax, hierarchy, cat, view, label="combine: concatenate", color=CURRENT_COLOR, linewidth=2,
                  names=names, zorder=3)
    allp = np.concatenate([joint_positions(hierarchy, p) for p in (base, cat, add)])
    setup_view(ax, view, allp)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def draw_matrix(ax, m, title: str | None = None, precision: int = 2, tol: float = 1e-9) -> list:
    """Draw one 4x4 matrix as a table of numbers: entries that equal the identity's are green, others orange.

    The orange grows darker with the entry's difference from the identity's entry.

    Returns
    -------
    list of matplotlib artists
        The coloured cells (an image), the 16 numbers and the two rules.
    """
    m = np.asarray(m, dtype=float)
    diff = np.abs(m - np.eye(4))
    rgb = np.empty((4, 4, 3))
    same = diff <= tol
    strength = np.clip(diff / (diff.max() + 1e-300), 0, 1)[..., None] if not same.all() else np.zeros((4, 4, 1))
    orange = np.array([1.0, 0.92, 0.80]) * (1 - strength) + np.array([0.98, 0.60, 0.25]) * strength
    rgb[:] = orange
    rgb[same] = (0.86, 0.95, 0.86)
    # the cells as imshow(rgb) puts them (pixel centres on whole numbers, row 0 at the top), drawn
    # through one Pillow resample: imshow's masked-array and colormap passes cost a live app ~20 ms a frame
    artists: list = [draw_affine_image(ax, np.round(255 * rgb).astype(np.uint8), extent=(-0.5, 3.5, 3.5, -0.5))]
    ax.set(xlim=(-0.5, 3.5), ylim=(3.5, -0.5), aspect="equal")
    for r in range(4):
        for c in range(4):
            v = 0.0 if abs(m[r, c]) < 0.5 * 10 ** (-precision) else m[r, c]
            artists.append(ax.text(c, r, f"{v:.{precision}f}", ha="center", va="center", fontsize=8))
    ax.set_xticks([])
    ax.set_yticks([])
    artists.append(ax.axvline(2.5, color="0.4", linewidth=0.8))
    artists.append(ax.axhline(2.5, color="0.4", linewidth=0.8))
    if title is not None:
        suffix = "  (= I)" if same.all() else ""
        ax.set_title(f"{title}{suffix}", fontsize=9)
    return artists


def plot_matrices(M, names: Sequence[str] | None = None, *, columns: int = 4, precision: int = 2,
                  title: str | None = None, tol: float = 1e-9, select: Sequence[int | str] | None = None) -> Figure:
    """A readable grid of 4x4 matrices, one small table per node, identity entries highlighted.

    Each table shows the numbers; an entry equal to the identity's entry (within ``tol``) is green,
    others orange, and a table that is exactly the identity says so in its title. The vertical and
    horizontal rules separate the 3x3 block (rotation and scale) from the translation column.

    Parameters
    ----------
    M : (n, 4, 4) or (4, 4) float
    names : sequence of str, optional
        Titles, one per matrix.
    columns : int
        Tables per row.
    precision : int
        Decimals shown.
    select : sequence of int or str, optional
        Show only these matrices (indices, or names when ``names`` is given).

    Returns
    -------
    Figure
    """
    M = np.asarray(M, dtype=float)
    if M.shape == (4, 4):
        M = M[None]
    if M.ndim != 3 or M.shape[1:] != (4, 4):
        raise ShapeError(f"M: expected (n, 4, 4) or (4, 4) matrices, got shape {M.shape}")
    names = [f"{k}" for k in range(len(M))] if names is None else list(names)
    if len(names) != len(M):
        raise ShapeError(f"names: {len(names)} names for {len(M)} matrices")
    idx = list(range(len(M)))
    if select is not None:
        idx = []
        for s in select:
            if isinstance(s, str) and s not in names:
                raise ShapeError(f"select: no matrix named {s!r}; names are {', '.join(names)}")
            k = names.index(s) if isinstance(s, str) else int(s)
            if not -len(M) <= k < len(M):
                raise ShapeError(f"select: index {k} is out of range for {len(M)} matrices")
            idx.append(k)
    cols = max(1, min(columns, len(idx)))
    rows = -(-len(idx) // cols)
    fig = Figure(figsize=(2.1 * cols, 2.2 * rows + (0.4 if title else 0)), layout="constrained")
    for k, i in enumerate(idx):
        ax = fig.add_subplot(rows, cols, k + 1)
        draw_matrix(ax, M[i], names[i], precision=precision, tol=tol)
    if title:
        fig.suptitle(title)
    return fig


def plot_identity_deviation(S, names: Sequence[str], ax=None, title: str = r"$\|S_n - I\|_F$ per joint",
                            ymax: float | None = None) -> Figure | None:
    """Bar chart of each skinning matrix's distance from the identity: all zero at the base pose.

    Returns the new Figure, or None when drawing into a given ``ax``.
    """
    from matplotlib.patches import Rectangle

    d = identity_deviation(S)
    fig = None
    if ax is None:
        fig = Figure(figsize=(max(4.0, 0.32 * len(d) + 1.5), 3.0), layout="constrained")
        ax = fig.add_subplot(1, 1, 1)
    # the bars as ax.bar makes them (width 0.8 about each joint's index), added without the data-limit
    # update ax.bar does per bar (the limits are set below): a live app draws them every frame
    for i, v in enumerate(d):
        ax.add_artist(Rectangle((i - 0.4, 0.0), 0.8, float(v), facecolor=CURRENT_COLOR if v > 1e-9 else "0.7",
                                edgecolor="none", linewidth=0))
    pad = 0.05 * (len(d) - 0.2)  # ax.bar's autoscaled x limits: the bars' span and 5 % margins
    ax.set_xlim(-0.4 - pad, len(d) - 0.6 + pad)
    if [t.get_text() for t in ax.get_xticklabels()] != list(names):  # a live figure's ticks stay as they are
        ax.set_xticks(range(len(d)))
        ax.set_xticklabels(names, rotation=70, fontsize=7)
    ax.set_ylim(0, ymax if ymax is not None else max(1.0, float(d.max()) * 1.1))
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", linewidth=0.4, alpha=0.5)
    return fig
