"""Figures of sprite sheets, UV rectangles, keyframe controllers and cut-out rigs (chapters 01, 02).

All matplotlib. Each function draws into ``ax`` (or new axes) and returns the figure.
"""

from __future__ import annotations

import threading

import numpy as np

from ..animation import MODES, KeyframeController, sample_keys
from ..cutout import CutoutRig
from ..io.godot import GodotScene
from ..sprites import SpriteSheet
from .affine_image import draw_affine_image
from .figure import Figure

__all__ = [
    "plot_sheet",
    "draw_sheet_grid",
    "draw_sheet_cell",
    "sheet_cell_title",
    "draw_keyframe_timeline",
    "draw_playhead",
    "plot_magnifier",
    "controller_cells",
    "plot_strip",
    "controller_mode_curves",
    "plot_controller_modes",
    "plot_interpolation",
    "plot_rig",
    "rig_title",
    "draw_rig",
    "draw_bones",
    "plot_rig_poses",
    "plot_channel_roles",
    "plot_gbot",
    "gbot_pose",
    "gbot_bounds",
    "set_gbot_view",
    "gbot_title",
    "draw_gbot",
    "plot_images",
    "plot_gbot_poses",
    "plot_inherit_scale",
]


class _PngFigure(Figure):
    """A figure outside pyplot that a notebook shows once, as a PNG, when it is a cell's value."""

    png_dpi = 90


def _figure(figsize=None):
    return _PngFigure(figsize=figsize)


def _subplots(*args, figsize=None, **kwargs):
    """A figure outside pyplot (so a notebook shows it once, as the cell's value) and its axes."""
    fig = _figure(figsize)
    return fig, fig.subplots(*args, **kwargs)


def _axes(ax, figsize=(5, 5)):
    if ax is None:
        return _subplots(figsize=figsize)
    return ax.figure, ax


def _unpack(asset, sheet):
    """Accept a SheetAsset or an (image, sheet) pair."""
    if sheet is None:
        return asset.image, asset.sheet, getattr(asset, "credit", "")
    return np.asarray(asset), sheet, ""


def plot_sheet(asset, sheet: SpriteSheet | None = None, index: int | None = None, origin: str = "bottom-left",
               ax=None, numbers: bool = True):
    """The sheet image in UV space with its cell grid, and frame ``index``'s UV rectangle, offset and scale.

    Parameters
    ----------
    asset : SheetAsset or (H, W[, C]) array
        A sheet asset, or an image together with ``sheet``.
    sheet : SpriteSheet, optional
    index : int, optional
        Frame whose cell is highlighted.
    origin : {"bottom-left", "top-left"}
        The v convention of the axes (and of the offset printed).
    numbers : bool
        Print each frame number in its cell.
    """
    img, sheet, credit = _unpack(asset, sheet)
    fig, ax = _axes(ax)
    draw_sheet_grid(ax, img, sheet, origin, numbers, credit)
    if index is not None:
        draw_sheet_cell(ax, sheet, index, origin)
        ax.set_title(sheet_cell_title(sheet, index, origin), fontsize=10)
    return fig


def draw_sheet_grid(ax, img, sheet: SpriteSheet, origin: str = "bottom-left", numbers: bool = True,
                    credit: str = "") -> list:
    """What :func:`plot_sheet` shows whichever cell is chosen: the image in UV space, the cell grid, the axes.

    A player draws it once (its background) and :func:`draw_sheet_cell` over it on every frame.

    Returns
    -------
    list of matplotlib.artist.Artist
        The image, the cells' rectangles and their numbers, the credit.
    """
    sheet.check_image(img)
    top_left = origin == "top-left"
    # imshow puts row 0 at the top of the extent: v = 1 (bottom-left) or v = 0 (top-left). An overview of a
    # big sheet does not need every pixel: a strided copy draws much faster and the UV extent is unchanged.
    k = max(1, int(np.ceil(max(img.shape[:2]) / 640)))
    out = [ax.imshow(img[::k, ::k], extent=(0, 1, 0, 1) if not top_left else (0, 1, 1, 0), interpolation="nearest")]
    rects = sheet.uv_rect(np.arange(sheet.count), origin)
    from matplotlib.patches import Rectangle

    for i, (u0, v0, u1, v1) in enumerate(rects):
        out.append(ax.add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, lw=0.6, ec="0.3")))
        if numbers and sheet.count <= 64:
            y = v1 - 0.04 * (v1 - v0) if not top_left else v0 + 0.04 * (v1 - v0)
            out.append(ax.text(u0 + 0.02 * (u1 - u0), y, str(i), fontsize=8, color="k", va="top",
                               bbox=dict(boxstyle="square,pad=0.1", fc="w", ec="none", alpha=0.7)))
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim((-0.02, 1.02) if not top_left else (1.02, -0.02))
    ax.set_xlabel("u")
    # two lines: in one, the bottom-left case is taller than a small sheet's axes
    ax.set_ylabel("v" + ("  (down: top-left origin)" if top_left else "  (up: bottom-left origin,\nthe image flipped on load)"))
    ax.set_aspect("equal" if img.shape[0] == img.shape[1] else "auto")
    if credit:
        out.append(ax.text(0, -0.1, credit, transform=ax.transAxes, fontsize=7, color="0.35", va="top"))
    return out


def draw_sheet_cell(ax, sheet: SpriteSheet, index: int, origin: str = "bottom-left") -> list:
    """Frame ``index``'s UV rectangle and the arrow from the origin to its offset, over :func:`draw_sheet_grid`.

    Returns
    -------
    list of matplotlib.artist.Artist
        The rectangle, the arrow and the offset's dot.
    """
    from matplotlib.patches import FancyArrowPatch, Rectangle

    u0, v0, u1, v1 = sheet.uv_rect(index, origin)
    return [ax.add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, lw=2.5, ec="crimson")),
            ax.add_patch(FancyArrowPatch((0, 0), (u0, v0), arrowstyle="-|>", mutation_scale=12, color="crimson",
                                         lw=1.5)),
            *ax.plot([u0], [v0], "o", color="crimson", ms=5)]


def draw_keyframe_timeline(ax, durations) -> list:
    """What :func:`draw_playhead` draws over: the keyframes as boxes along the time axis, each numbered.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        A thin axes: its x axis becomes the controller's time ``t`` in seconds, ``0..T``.
    durations : sequence of float
        The keyframes' durations :math:`d_i` (seconds): keyframe i spans :math:`[t_i, t_i + d_i)`,
        :math:`t_i = \\sum_{j<i} d_j`.

    Returns
    -------
    list of matplotlib.artist.Artist
    """
    from matplotlib.patches import Rectangle

    d = np.asarray(durations, dtype=float)
    starts = np.concatenate([[0.0], np.cumsum(d)])
    out = []
    for i, (t0, di) in enumerate(zip(starts[:-1], d)):
        out.append(ax.add_patch(Rectangle((t0, 0.0), di, 1.0, fill=False, lw=0.6, ec="0.45")))
        out.append(ax.text(t0 + di / 2, 0.5, str(i), ha="center", va="center", fontsize=7, color="0.35"))
    ax.set(xlim=(0.0, starts[-1]), ylim=(0.0, 1.0), yticks=[])
    ax.set_xlabel("controller time t (s): the keyframes along it", fontsize=8)
    ax.tick_params(labelsize=7, length=2)
    return out


def draw_playhead(ax, durations, current: int, time: float, direction: int = 1) -> list:
    """The playhead over :func:`draw_keyframe_timeline`: keyframe ``current`` filled, a line at ``time``.

    The line is where ``t`` is; the box it is in is ``current``, and how far along that box it is, ``param``.
    A small arrow head on the line points the way the playhead moves (``direction``, -1 while a pingpong
    plays back or the rate is negative).

    Returns
    -------
    list of matplotlib.artist.Artist
    """
    from matplotlib.patches import Rectangle

    d = np.asarray(durations, dtype=float)
    t0 = float(np.sum(d[:current]))
    return [ax.add_patch(Rectangle((t0, 0.0), d[current], 1.0, fc="#f4c7c3", ec="crimson", lw=1.2, zorder=0.5)),
            ax.axvline(time, color="crimson", lw=1.5),
            *ax.plot([time], [0.5], ">" if direction >= 0 else "<", color="crimson", ms=5)]


def sheet_cell_title(sheet: SpriteSheet, index: int, origin: str = "bottom-left") -> str:
    """``"frame i: offset (u, v), scale (su, sv)"``: frame ``index``'s UV offset (in the ``origin`` convention) and scale."""
    u0, v0 = sheet.uv_rect(index, origin)[:2]
    s = sheet.uv_scale
    return f"frame {index}: offset ({u0:.4g}, {v0:.4g}), scale ({s[0]:.4g}, {s[1]:.4g})"


def plot_magnifier(asset, sheet: SpriteSheet | None = None, index: int = 0, figsize=(10, 4.6)):
    """The slides' "rectangular magnifying glass": the plane's default UV square mapped onto one cell.

    Left: the plane, drawn by rasterizing it through the shader line ``uv * scale + offset``. Right:
    the sheet in UV space, with the cell that the plane's corners land on.
    """
    from matplotlib.patches import ConnectionPatch, Rectangle

    img, sheet, credit = _unpack(asset, sheet)
    fig, (a0, a1) = _subplots(1, 2, figsize=figsize, gridspec_kw=dict(width_ratios=(1, 1.25)))
    frame = sheet.plane_image(img, index)
    a0.imshow(frame, extent=(0, 1, 0, 1), interpolation="nearest")
    a0.add_patch(Rectangle((0, 0), 1, 1, fill=False, lw=2, ec="navy"))
    a0.set_title("plane with default UVs (0..1)", fontsize=10)
    a0.set_xlabel("u")
    a0.set_ylabel("v", rotation=0, labelpad=8)  # upright: a turned "v" reads as ">"
    a0.set_xlim(-0.1, 1.1)
    a0.set_ylim(-0.1, 1.1)
    plot_sheet(img, sheet, index, ax=a1, numbers=sheet.count <= 36)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    final = sheet.uv_transform(corners, index)
    for c, f in zip(corners, final):
        a0.annotate(f"({c[0]:g},{c[1]:g})", c, fontsize=8, color="navy", ha="center",
                    xytext=(0, -11 if c[1] == 0 else 5), textcoords="offset points")
        fig.add_artist(ConnectionPatch(xyA=c, coordsA=a0.transData, xyB=f, coordsB=a1.transData, color="crimson",
                                       lw=0.8, ls="--", alpha=0.8))
    a1.set_title(f"uvFinal = uv * {np.round(sheet.uv_scale, 4).tolist()} + {np.round(sheet.uv_offset(index), 4).tolist()}",
                 fontsize=10)
    if credit:
        fig.text(0.01, 0.01, credit, fontsize=7, color="0.35")
    fig.tight_layout()
    return fig


def controller_cells(frames, controller: KeyframeController, dt: float, count: int | None = None):
    r"""The cells a keyframe controller shows, and its direction, after each of ``count`` updates by ``dt``.

    The controller is copied (its playhead and direction included), so the one passed is untouched.
    Step 0 is the controller as given; step k is after k updates, at time played :math:`k\,dt`.

    Parameters
    ----------
    frames : sequence of int
        The sheet cell of each keyframe: keyframe ``i`` shows ``frames[i % len(frames)]``.
    controller : KeyframeController
    dt : float
        Seconds per update (negative plays backwards).
    count : int, optional
        Steps to take; default: enough to see the mode at the ends, one pass there and back
        (``2 k + 1`` for a pingpong of k keyframes), else ``max(k, 8)``.

    Returns
    -------
    times : (count,) float
        Time played at each step, :math:`k\,dt` seconds.
    cells : (count,) int
        The cell shown at each step.
    directions : (count,) int
        +1 while the playhead runs forwards along the timeline, -1 backwards
        (:attr:`KeyframeController.direction` times the sign of ``dt``).
    """
    import copy

    frames = [int(f) for f in frames]
    k = len(controller.durations)
    if count is None:
        count = 2 * k + 1 if controller.mode == "pingpong" else max(k, 8)
    c = copy.deepcopy(controller)
    times, cells, directions = [], [], []
    for step in range(int(count)):
        times.append(step * dt)
        cells.append(frames[c.current % len(frames)])
        directions.append(c.direction * (1 if dt >= 0 else -1))
        c.update(dt)
    return np.array(times, float), np.array(cells, int), np.array(directions, int)


def plot_strip(asset, sheet: SpriteSheet | None = None, frames=None, controller: KeyframeController | None = None,
               dt: float | None = None, count: int | None = None, columns: int = 6, figsize=None):
    """A film strip: the frames of a sequence side by side, or the frames a controller shows at steps of ``dt``.

    Parameters
    ----------
    frames : sequence of int, optional
        Cell indices; default: every frame of the sheet (at most 16).
    controller : KeyframeController, optional
        When given with ``dt``, the strip shows the cells of :func:`controller_cells` (``count``
        steps, by default one pass there and back for a pingpong), each labelled with the time
        played and an arrow for the playhead's direction; the controller is untouched.
    columns : int
        Panels per row; a longer strip wraps onto more rows. Six keep a panel and its title readable in a
        notebook (nine rows of 1.4 in are shrunk to about 60 %, 8 pt titles to 5 px).
    """
    img, sheet, credit = _unpack(asset, sheet)
    frames = list(range(min(sheet.count, 16))) if frames is None else [int(f) for f in frames]
    shown, labels = frames, [f"frame {f}" for f in frames]
    if controller is not None and dt is not None:
        times, cells, directions = controller_cells(frames, controller, dt, count)
        shown = cells.tolist()
        labels = [f"t={t:.2f}s\ncell {c} {'→' if d > 0 else '←'}" for t, c, d in zip(times, cells, directions)]
    n = len(shown)
    cols = max(1, min(n, int(columns)))
    rows = -(-n // cols)
    fig, axes = _subplots(rows, cols, figsize=figsize or (min(1.4 * cols, 16), 1.9 * rows), squeeze=False)
    for k, a in enumerate(axes.flat):
        if k >= n:
            a.set_axis_off()
            continue
        a.imshow(sheet.plane_image(img, shown[k]), interpolation="nearest")
        a.set_title(labels[k], fontsize=9)
        a.set_xticks([])
        a.set_yticks([])
    if credit:
        fig.text(0.01, 0.0, credit, fontsize=7, color="0.35")
    fig.tight_layout()
    return fig


def controller_mode_curves(durations, dt: float = 0.02, duration: float | None = None, rate: float = 1.0):
    r"""``current + param`` against time played for each mode, from a controller updated every ``dt`` seconds.

    Parameters
    ----------
    durations : sequence of float
        Keyframe durations in seconds.
    dt : float
        Seconds per update.
    duration : float, optional
        Seconds played (default 2.5 times the timeline's length).
    rate : float

    Returns
    -------
    dict of str to (times (m,) float, values (m,) float)
        One entry per mode of :data:`coursekit.animation.MODES`. ``values[k]`` is
        :math:`\text{current} + \text{param}` after ``k`` updates (``times[k] = k dt``); where a loop
        wraps around, a NaN in both arrays breaks the line.
    """
    total = float(np.sum(durations))
    duration = 2.5 * total if duration is None else duration
    steps = int(np.ceil(duration / dt))
    curves = {}
    for mode in MODES:
        c = KeyframeController(durations, mode, rate)
        t, y = [0.0], [c.current + c.param]
        for k in range(steps):
            c.update(dt)
            value = c.current + c.param
            if value < y[-1] - 0.5 * len(durations) and c.rate > 0 or value > y[-1] + 0.5 * len(durations) and c.rate < 0:
                t.append(np.nan)  # break the line where a loop wraps around
                y.append(np.nan)
            t.append((k + 1) * dt)
            y.append(value)
        curves[mode] = (np.array(t), np.array(y))
    return curves


def plot_controller_modes(durations, dt: float = 0.02, duration: float | None = None, rate: float = 1.0,
                          figsize=(9, 5.2)):
    """``current + param`` over time for the three modes (:func:`controller_mode_curves`), one panel each.

    The modes agree until the playhead first reaches an end of the timeline; one axes per mode (sharing
    both axes) keeps each line visible there, where on one axes they would hide each other.
    """
    curves = controller_mode_curves(durations, dt, duration, rate)
    ends = np.cumsum(durations)
    fig, axes = _subplots(len(curves), 1, figsize=figsize, sharex=True, sharey=True)
    notes = {"loop": "starts over", "pingpong": "plays back", "clamp": "stops at the end"}
    for k, (ax, (mode, (t, y))) in enumerate(zip(axes, curves.items())):
        # a marker every 0.1 s of play (not every update: those are too dense to see)
        marks = np.flatnonzero(np.isfinite(t) & (np.abs(t / 0.1 - np.round(t / 0.1)) < 1e-6)).tolist()
        ax.plot(t, y, "-", marker="o", ms=3, markevery=marks, lw=2, color=f"C{k}", label=mode)
        for b in range(1, len(durations)):
            ax.axhline(b, color="0.88", lw=0.8, zorder=0)
        for m in range(1, int(np.nanmax(t) // ends[-1]) + 1):
            ax.axvline(m * ends[-1], color="0.75", lw=0.8, ls=":", zorder=0)
        ax.set_ylabel("current\n+ param", fontsize=8)
        ax.set_yticks(range(len(durations) + 1))
        ax.tick_params(labelsize=8)
        ax.text(0.005, 0.92, f"{mode}: {notes.get(mode, '')}", transform=ax.transAxes, fontsize=9, va="top",
                color=f"C{k}", fontweight="bold", bbox=dict(boxstyle="square,pad=0.2", fc="w", ec="none", alpha=0.8))
    axes[-1].set_xlabel("time played (s); dotted: multiples of the timeline's length T"
                        + (f", rate {rate:g}" if rate != 1 else ""))
    axes[0].set_title(f"keyframe controller, durations {[round(float(d), 3) for d in durations]} s, "
                      f"T = {ends[-1]:.3g} s", fontsize=10)
    fig.tight_layout()
    return fig


def plot_interpolation(keys2d=None, samples: int = 200, figsize=(10, 4.2)):
    """Lerp versus Catmull-Rom through the same closed loop of 4 key points, side by side.

    Left: the paths in the plane (lerp turns sharply at every key; Catmull-Rom passes through the keys
    smoothly, each point influenced by 4 keys). Right: the x coordinate against the key parameter.
    """
    keys = np.array([[0.0, 0.0], [1.0, 0.9], [2.2, 0.2], [1.1, -0.8]]) if keys2d is None else np.asarray(keys2d, float)
    k = len(keys)
    s = np.linspace(0, k, samples * k // 4 + 1)
    lin = sample_keys(keys, s, "linear")
    cr = sample_keys(keys, s, "catmull-rom")
    fig, (a0, a1) = _subplots(1, 2, figsize=figsize)
    a0.plot(lin[:, 0], lin[:, 1], "--", color="tab:gray", lw=2, label="lerp (2 influences)")
    a0.plot(cr[:, 0], cr[:, 1], color="tab:blue", lw=2, label="Catmull-Rom (4 influences)")
    a0.plot(keys[:, 0], keys[:, 1], "o", color="crimson", ms=8, zorder=5)
    centre = keys.mean(axis=0)
    for i, p in enumerate(keys):
        # outward from the loop's centre, so that the label is off the curve
        u = (p - centre) / (np.linalg.norm(p - centre) or 1.0)
        a0.annotate(f"key {i}", p, xytext=tuple(9 * u), textcoords="offset points", fontsize=9,
                    ha="left" if u[0] > 0.3 else "right" if u[0] < -0.3 else "center",
                    va="bottom" if u[1] > 0.3 else "top" if u[1] < -0.3 else "center")
    i = 1  # tangent at key 1: (p2 - p0) / 2
    tan = (keys[(i + 1) % k] - keys[(i - 1) % k]) / 2
    a0.annotate("", keys[i] + 0.5 * tan, keys[i], arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=1.5))
    a0.text(*(keys[i] + 0.5 * tan), "  tangent (p2-p0)/2", fontsize=8, color="tab:blue")
    # room around the loop for the key labels (right of their key), and the legend under the axes: inside
    # it would sit on the curve whatever corner it took
    lo, hi = np.minimum(lin.min(axis=0), cr.min(axis=0)), np.maximum(lin.max(axis=0), cr.max(axis=0))
    pad = 0.08 * (hi - lo).max()
    a0.set_xlim(lo[0] - 4 * pad, hi[0] + 4 * pad)
    a0.set_ylim(lo[1] - 2 * pad, hi[1] + 2 * pad)
    a0.set_aspect("equal")
    a0.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, frameon=False)
    a0.set_title("4 key poses on a loop", fontsize=10)
    a1.plot(s, lin[:, 0], "--", color="tab:gray", lw=2, label="lerp")
    a1.plot(s, cr[:, 0], color="tab:blue", lw=2, label="Catmull-Rom")
    a1.plot(np.arange(k + 1), np.append(keys[:, 0], keys[0, 0]), "o", color="crimson")
    a1.set_xlabel("key parameter s = current + param")
    a1.set_ylabel("x")
    a1.legend(fontsize=8)
    a1.set_title("one channel over the loop: kinks vs smooth", fontsize=10)
    fig.tight_layout()
    return fig


def _affine2d(W: np.ndarray):
    from matplotlib.transforms import Affine2D

    return Affine2D(np.array([[W[0, 0], W[0, 1], W[0, 3]], [W[1, 0], W[1, 1], W[1, 3]], [0, 0, 1]]))


def plot_rig(rig: CutoutRig, s: float | None = None, ax=None, joints: bool = True, planes: bool = False,
             title: str | None = None, figsize=(4, 5)):
    """The cut-out rig: every part's current sprite cell on its plane (an image through the part's affine world matrix).

    Parameters
    ----------
    s : float, optional
        Key parameter of the skeleton pose; default: the skeleton controller's.
    joints : bool
        Draw the joints and the bones between them.
    planes : bool
        Outline each plane.
    title : str, optional
        Default: :func:`rig_title`.
    """
    fig, ax = _axes(ax, figsize)
    draw_rig(ax, rig, s, joints, planes)
    pts = rig.world_matrices(s)[:, :2, 3]
    corners = rig.part_corners(s).reshape(-1, 2)
    lo, hi = np.minimum(corners.min(0), pts.min(0)), np.maximum(corners.max(0), pts.max(0))
    pad = 0.08 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title if title is not None else rig_title(rig, s), fontsize=9)
    return fig


def rig_title(rig: CutoutRig, s: float | None = None) -> str:
    """``"name: pose s = 1.25"``: the rig's name and key parameter (default: the skeleton controller's)."""
    return f"{rig.name}: pose s = {rig.pose_parameter if s is None else s:.2f}"


def draw_rig(ax, rig: CutoutRig, s: float | None = None, joints: bool = True, planes: bool = False,
             cells: dict | None = None) -> list:
    """The parts of :func:`plot_rig` (each one's cell on its plane, back to front), its joints and bones, into ``ax``.

    The axes' limits, aspect and title are left alone.

    Parameters
    ----------
    cells : dict, optional
        Kept by a caller that draws the rig frame after frame: the parts' cell images by
        ``(part, cell)``, filled as they are first drawn (a cell is the same image every time).

    Returns
    -------
    list of matplotlib.artist.Artist
        The parts' images, then the planes' outlines, bones and joints that were asked for.
    """
    K = rig.world_matrices(s)
    W = rig.part_world_matrices(s, K=K)
    frames = rig.part_frames()
    order = np.argsort([p.depth for p in rig.parts], kind="stable")
    out = []
    corners = rig.part_corners(s) if planes else None
    for i in order:
        part = rig.parts[i]
        key = (i, frames[i])
        cell = cells.get(key) if cells is not None else None
        if cell is None:
            cell = part.sheet.plane_image(part.image, frames[i])
            if cells is not None:
                cells[key] = cell
        out.append(draw_affine_image(ax, cell, transform=_affine2d(W[i]) + ax.transData, zorder=2 + 0.01 * i))
        if planes:
            c = corners[i]
            out += ax.plot(*np.vstack([c, c[:1]]).T, color="0.5", lw=0.7, zorder=10)
    if joints:
        out += draw_bones(ax, rig.hierarchy.parents, K[:, :2, 3], markersize=4)
    return out


def draw_bones(ax, parents, points, markersize: float = 4) -> list:
    """A 2D skeleton: a crimson line from each joint's parent to it, and a dot on each joint.

    Parameters
    ----------
    parents : (n,) int
        Parent index of each joint, -1 for a root.
    points : (n, 2) float
        The joints' positions.

    Returns
    -------
    list of matplotlib.lines.Line2D
        The bones (one line, NaN between bones: one artist to draw, not one a bone) and the joints.
    """
    parents = np.asarray(parents)
    pts = np.asarray(points, dtype=float)
    child = np.flatnonzero(parents >= 0)
    segs = np.full((len(child), 3, 2), np.nan)
    segs[:, 0], segs[:, 1] = pts[parents[child]], pts[child]
    segs = segs.reshape(-1, 2)
    return [*ax.plot(segs[:, 0], segs[:, 1], color="crimson", lw=1.2, zorder=20),
            *ax.plot(pts[:, 0], pts[:, 1], "o", color="crimson", ms=markersize, zorder=21)]


def plot_rig_poses(rig: CutoutRig, values=None, figsize=None):
    """The rig at several key parameters side by side (default: its key poses 0, 1, ..., k-1)."""
    values = list(range(rig.key_poses.shape[0])) if values is None else list(values)
    fig, axes = _subplots(1, len(values), figsize=figsize or (2.6 * len(values), 3.4), squeeze=False)
    for a, s in zip(axes[0], values):
        plot_rig(rig, s=s, ax=a, title=f"s = {s:g}")
    fig.tight_layout()
    return fig


def plot_channel_roles(rig: CutoutRig, key: int = 1, figsize=(10, 3.6)):
    """Why joints rotate, translate *and* scale: key pose ``key`` built up one channel kind at a time.

    Panels: the rest (key 0 translations, no rotation, unit scale); rotations only; rotations and
    translations (the hip bob and the head nod); everything, including scale (the torso squash).
    """
    k0, kk = rig.key_poses[0], rig.key_poses[key]
    rest = k0.copy()
    rest[:, 2], rest[:, 3:] = 0.0, 1.0
    rot = rest.copy()
    rot[:, 2] = kk[:, 2]
    rot_t = rot.copy()
    rot_t[:, :2] = kk[:, :2]
    full = kk.copy()
    variants = [("rest", rest), ("rotate", rot), ("rotate + translate", rot_t), ("rotate + translate + scale", full)]
    fig, axes = _subplots(1, 4, figsize=figsize)
    saved = rig.key_poses
    try:
        for a, (label, pose) in zip(axes, variants):
            rig.key_poses = np.repeat(pose[None], saved.shape[0], axis=0)
            plot_rig(rig, s=0.0, ax=a, title=label)
    finally:
        rig.key_poses = saved
    lims = np.array([[*a.get_xlim(), *a.get_ylim()] for a in axes])
    for a in axes:
        a.set_xlim(lims[:, 0].min(), lims[:, 1].max())
        a.set_ylim(lims[:, 2].min(), lims[:, 3].max())
    fig.suptitle(f"key pose {key}, one kind of channel at a time", fontsize=10)
    fig.tight_layout()
    return fig


def plot_gbot(scene: GodotScene, atlas: np.ndarray, animation: str | None = None, time: float = 0.0, ax=None,
              bones: bool = True, credit: str = "", figsize=(4, 5)):
    """The Godot gBot cut-out: every sub-polygon of every part drawn from the atlas with its own affine map.

    Each sub-polygon's affine map is the least-squares fit from its atlas (uv) coordinates to its
    skinned positions; for sub-polygons bound rigidly to one bone it is exactly that bone's S = K B.
    Godot's y axis points down, so the axes are flipped.
    """
    fig, ax = _axes(ax, figsize)
    posed, K = gbot_pose(scene, animation, time)
    draw_gbot(ax, scene, atlas, posed, K if bones else None)
    allpts = np.vstack(posed)
    set_gbot_view(ax, allpts.min(0), allpts.max(0))
    ax.set_title(gbot_title(animation, time), fontsize=9)
    if credit:
        ax.text(0, -0.02, credit, transform=ax.transAxes, fontsize=6, color="0.35", va="top", wrap=True)
    return fig


def gbot_pose(scene: GodotScene, animation: str | None = None, time: float = 0.0) -> tuple[list, np.ndarray]:
    """The posed vertices of every part of ``scene`` and K, the bones' world transforms, at ``time`` of ``animation``.

    Returns
    -------
    posed : list of (v_p, 2) float
        Each part's vertices, skinned with S = K B (:meth:`GodotScene.part_vertices`), y down.
    K : (n, 4, 4) float
    """
    K = scene.pose_world(animation, time)
    S = K @ scene.bind_matrices()
    return [scene.part_vertices(p.name, S=S) for p in scene.parts], K


def gbot_bounds(scene: GodotScene, animation: str | None = None, samples: int = 41) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``, each ``(2,)``: the box holding every vertex of gBot at ``samples`` times over ``animation``.

    A player keeps these limits for the whole animation, so that the view does not move (nor
    need a full redraw) from frame to frame.
    """
    length = scene.animations[animation].length if animation is not None else 0.0
    pts = np.vstack([np.vstack(gbot_pose(scene, animation, t)[0]) for t in np.linspace(0.0, length, samples)])
    return pts.min(0), pts.max(0)


def set_gbot_view(ax, lo, hi) -> None:
    """Limits (5 % padding, y down as in Godot), equal aspect and no ticks for gBot inside the box ``lo``, ``hi``."""
    pad = 0.05 * float(np.max(np.asarray(hi) - np.asarray(lo)))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(hi[1] + pad, lo[1] - pad)  # y down
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def gbot_title(animation: str | None, time: float) -> str:
    """``"gBot: walk, t = 0.50 s"`` (``"gBot: scene pose"`` without an animation)."""
    return f"gBot: {animation or 'scene pose'}" + (f", t = {time:.2f} s" if animation else "")


def draw_gbot(ax, scene: GodotScene, atlas: np.ndarray, posed, K: np.ndarray | None = None,
              images: list | None = None) -> list:
    """gBot's sub-polygons in the pose ``posed`` (:func:`gbot_pose`), each from the atlas by its affine map, and its bones.

    Parameters
    ----------
    posed : list of (v_p, 2) float
        Each part's posed vertices.
    K : (n, 4, 4) float, optional
        The bones' world transforms; None draws no bones.
    images : list, optional
        Kept by a caller that draws the same scene and atlas into ``ax`` frame after frame and removes
        the last frame's artists before the next (a :class:`~coursekit.viz.widgets.live.LiveFigure`):
        the images made the first time, ``(Affine2D, AffineImage)`` pairs, are added again with this
        pose's maps.

    Returns
    -------
    list of matplotlib.artist.Artist
        One :class:`~coursekit.viz.affine_image.AffineImage` per sub-polygon (clipped to it), then the bones.
    """
    from matplotlib.transforms import Affine2D

    # images removed from their axes (the last frame's) are drawn again with their new maps: making
    # 33 images costs 10 ms
    reuse = bool(images) and all(im.axes is None for _, im in images)
    made = images if reuse else []
    out = []
    k = 0
    for xy, pieces in zip(posed, _gbot_pieces(scene, atlas)):
        for sub, extent, crop, A, pinv in pieces:
            M = pinv @ xy[sub]  # (3, 2): the least-squares xy = [u v 1] M
            matrix = np.array([[M[0, 0], M[1, 0], M[2, 0]], [M[0, 1], M[1, 1], M[2, 1]], [0, 0, 1]])
            if reuse:
                affine, im = made[k]
                affine.set_matrix(matrix)
                ax.add_image(im)
            else:
                affine = Affine2D(matrix)
                im = draw_affine_image(ax, crop, extent=extent, transform=affine + ax.transData,
                                       interpolation="bilinear", zorder=2)
                made.append((affine, im))
            k += 1
            outline = A @ M
            im.region = [outline.min(0), outline.max(0)]  # the sub-polygon mapped: nothing else of the crop shows
            out.append(im)
    if images is not None and not reuse:
        images[:] = made
    if K is not None:
        out += draw_bones(ax, scene.hierarchy.parents, K[:, :2, 3], markersize=3)
    return out


_GBOT_PIECES: dict = {}  # (id(scene), id(atlas)) -> (scene, atlas, pieces), oldest first
_GBOT_LOCK = threading.Lock()


def _gbot_pieces(scene: GodotScene, atlas: np.ndarray) -> list:
    """For each part, its sub-polygons' ``(indices, extent, crop, [u v 1], pinv([u v 1]))``: what no pose changes.

    The crop is the atlas's RGBA under the sub-polygon's bounding box, its alpha multiplied by how
    much of each texel the sub-polygon covers (:func:`_coverage`): the crop drawn through any affine
    map is the sub-polygon's texture clipped to the sub-polygon. Kept for the last few (scene, atlas)
    pairs: a player draws the same pieces frame after frame.
    """
    key = (id(scene), id(atlas))
    hit = _GBOT_PIECES.get(key)
    if hit is not None and hit[0] is scene and hit[1] is atlas:
        return hit[2]
    pieces = []
    for part in scene.parts:
        mine = []
        for sub in part.polygons:
            uv = part.uv[sub]
            x0, y0 = np.floor(uv.min(0)).astype(int)
            x1, y1 = np.ceil(uv.max(0)).astype(int)
            x0, y0 = max(x0, 0), max(y0, 0)
            crop = atlas[y0:y1, x0:x1]
            if crop.size == 0:
                continue
            rgba = np.empty(crop.shape[:2] + (4,), np.uint8)
            rgba[..., :3] = crop[..., :3] if crop.dtype == np.uint8 else np.round(255 * crop[..., :3])
            a = crop[..., 3] if crop.shape[2] == 4 else np.full(crop.shape[:2], 255 if crop.dtype == np.uint8 else 1.0)
            a = a / 255.0 if crop.dtype == np.uint8 else np.asarray(a, float)
            rgba[..., 3] = np.round(255 * a * _coverage(uv - (x0, y0), crop.shape[1], crop.shape[0]))
            A = np.c_[uv, np.ones(len(sub))]
            mine.append((sub, (x0, x1, y1, y0), rgba, A, np.linalg.pinv(A)))
        pieces.append(mine)
    with _GBOT_LOCK:  # apps draw on their own threads
        while len(_GBOT_PIECES) >= 4:
            _GBOT_PIECES.pop(next(iter(_GBOT_PIECES)))
        _GBOT_PIECES[key] = (scene, atlas, pieces)
    return pieces


def _coverage(polygon: np.ndarray, width: int, height: int, supersample: int = 3) -> np.ndarray:
    """``(height, width)`` float in [0, 1]: how much of each pixel ``[c, c+1] x [r, r+1]`` the ``(k, 2)`` polygon covers.

    Each pixel is ``supersample**2`` samples at the centres of its sub-pixels; a sample counts where
    it is inside the polygon (:meth:`matplotlib.path.Path.contains_points`).
    """
    from matplotlib.path import Path

    s = int(supersample)
    t = (np.arange(s) + 0.5) / s
    xs, ys = np.arange(width)[:, None] + t, np.arange(height)[:, None] + t  # (w, s), (h, s)
    X, Y = np.meshgrid(xs.ravel(), ys.ravel())
    inside = Path(np.asarray(polygon, float)).contains_points(np.c_[X.ravel(), Y.ravel()])
    return inside.reshape(height, s, width, s).mean(axis=(1, 3))


def plot_images(images, titles=(), figsize=None):
    """Images side by side with titles (e.g. the same plane sampled two ways)."""
    n = len(images)
    fig, axes = _subplots(1, n, figsize=figsize or (2.2 * n, 2.5), squeeze=False)
    for a, img, title in zip(axes[0], images, list(titles) + [""] * n):
        a.imshow(img, interpolation="nearest")
        a.set_title(title, fontsize=9)
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    return fig


def plot_gbot_poses(scene: GodotScene, atlas: np.ndarray, poses=((None, 0.0), ("walk", 0.6), ("run", 0.3)),
                    credit: str = "", figsize=None):
    """gBot in several ``(animation, time)`` poses side by side (``None``: the pose saved in the scene)."""
    fig, axes = _subplots(1, len(poses), figsize=figsize or (3.4 * len(poses), 4.6), squeeze=False)
    for ax, (anim, t) in zip(axes[0], poses):
        plot_gbot(scene, atlas, anim, t, ax=ax)
    if credit:
        fig.text(0.01, 0.01, credit, fontsize=7, color="0.35")
    return fig


def plot_inherit_scale(rig: CutoutRig, s: float = 1.0, part: str | None = "hand_front", figsize=(11, 4.2)):
    """The rig at pose ``s`` with plain FK (children inherit the parent's scale, and rotated ones shear) and
    with scale inheritance off (:func:`coursekit.cutout.world_matrices_without_inherited_scale`), each whole
    and, when ``part`` names a part, zoomed onto that part with its plane outlined."""
    import copy

    from ..cutout import world_matrices_without_inherited_scale

    off = copy.copy(rig)
    off.world_matrices = lambda s=None: world_matrices_without_inherited_scale(rig.hierarchy, rig.local_matrices(s))
    rigs = [("inherit scale (plain FK)", rig), ("inherit scale off", off)]
    panels = rigs + ([(f"{part}, zoomed: {label.split(' (')[0]}", r) for label, r in rigs] if part else [])
    fig, axes = _subplots(1, len(panels), figsize=figsize, squeeze=False)
    axes = axes[0]
    for a, (label, r) in zip(axes, panels):
        plot_rig(r, s=s, ax=a, planes=True, title=label)
    lims = np.array([[*a.get_xlim(), *a.get_ylim()] for a in axes[:2]])
    for a in axes[:2]:
        a.set_xlim(lims[:, 0].min(), lims[:, 1].max())
        a.set_ylim(lims[:, 2].min(), lims[:, 3].max())
    if part:
        k = rig.part_index(part)
        c = np.concatenate([rig.part_corners(s)[k], off.part_corners(s)[k]])
        mid, half = (c.min(0) + c.max(0)) / 2, 0.75 * (c.max(0) - c.min(0)).max()
        for a in axes[2:]:
            a.set_xlim(mid[0] - half, mid[0] + half)
            a.set_ylim(mid[1] - half, mid[1] + half)
    fig.suptitle(f"key pose s = {s:g}: the torso's non-uniform scale, with and without inheritance", fontsize=10)
    fig.tight_layout()
    return fig
