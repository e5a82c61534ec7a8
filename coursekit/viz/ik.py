"""Figures of IK chains, iterations and paths (chapter 07), in matplotlib.

:data:`COLORS` gives each solver its colour in every figure and app of the chapter. The skinned
leg is computed in :mod:`coursekit.ik.skinned`; :func:`ik_skinned_tube` is its name here, with
chapter 06's two-bone tube as the default asset.

The classic figures of the chapter: the Jacobian's columns as velocities at the end effector
(:func:`plot_jacobian_columns`), FABRIK's two passes (:func:`plot_fabrik_passes`, after Aristidou and
Lasenby 2011, figure 1), the frames of a Denavit-Hartenberg table (:func:`plot_dh_frames`) and a 3D
two-bone reach with a pole vector on the humanoid (:func:`plot_limb_reach`). Every planar plot labels
its axes x and y (the chain's plane, in the chain's length unit).
"""

from __future__ import annotations

import numpy as np

from ..errors import IKError

__all__ = [
    "plot_chain",
    "draw_poses",
    "plot_iterations",
    "plot_error_curves",
    "plot_two_bone",
    "plot_path_trace",
    "ik_skinned_tube",
    "draw_skinned_tube",
    "plot_skinned_tube",
    "draw_jacobian_columns",
    "plot_jacobian_columns",
    "plot_fabrik_passes",
    "draw_dh_frames",
    "plot_dh_frames",
    "plot_limb_reach",
    "COLORS",
]

#: Matplotlib colour of each solver (``ck.ik.METHODS``), the same in every chapter 07 figure.
COLORS = {"dls": "C0", "pinv": "C1", "transpose": "C2", "ccd": "C3", "fabrik": "C4"}


def _ax(ax, figsize=(5, 5)):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def _label_xy(ax) -> None:
    ax.set_xlabel("x")
    ax.set_ylabel("y")


#: Colour of the joint-limit wedges.
LIMIT_COLOR = "C2"


def _tidy_3d(ax, nbins: int = 4, labelsize: float = 7) -> None:
    """Few ticks and small tick labels on a 3D axes, so that neighbouring labels do not overlap."""
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins))
    ax.tick_params(labelsize=labelsize, pad=0)


def plot_chain(chain, angles, ax=None, color="k", alpha=1.0, limits=True, lw=2.5, label=None):
    """Draw a planar chain: links as lines, joints as dots, and (``limits``) each joint's allowed range
    of relative angle as a shaded wedge around the previous link's direction."""
    from matplotlib.patches import Wedge

    ax = _ax(ax)
    P = chain.joint_positions(angles)
    ax.plot(P[:, 0], P[:, 1], "-", color=color, alpha=alpha, lw=lw, label=label, solid_capstyle="round")
    ax.plot(P[:-1, 0], P[:-1, 1], "o", color=color, alpha=alpha, ms=4)
    if limits and chain.limits is not None:
        # wedge i: the directions link i may take, the previous link's direction plus [lo, hi]
        phi = np.concatenate([[0.0], np.cumsum(angles)[:-1]])
        r = 0.45 * min(chain.lengths)
        for i, (lo, hi) in enumerate(chain.limits):
            lo, hi = max(lo, -np.pi), min(hi, np.pi)
            ax.add_artist(Wedge(P[i], r, np.degrees(phi[i] + lo), np.degrees(phi[i] + hi), facecolor=LIMIT_COLOR,
                               alpha=0.3 * alpha, edgecolor=LIMIT_COLOR, lw=1.0, zorder=0,
                               label="joint limits" if i == 0 else None))
    ax.set_aspect("equal")
    _label_xy(ax)
    return ax


def draw_poses(ax, chain, angles, color="k", alpha=1.0, lw: float = 1.0, ms: float = 4.0, zorder: float = 2,
               levels: int = 8) -> list:
    """Draw many poses of a planar chain at once: the links as one line collection, the joints in a few marker lines.

    The look of :func:`plot_chain` without the limit wedges (round caps and joins, dots of diameter
    ``ms`` points), in a handful of artists however many poses there are, so that a figure with
    hundreds of faded iterations stays cheap to draw. Each pose's links get its own opacity; the
    joints are grouped by opacity rounded to ``levels`` steps (one marker line per step: a marker
    line is stamped, a scatter of differently coloured dots is drawn dot by dot, ten times slower).

    Parameters
    ----------
    ax : matplotlib Axes
    chain : PlanarChain
    angles : (k, n) float
        Relative joint angles of the k poses, radians.
    color : matplotlib colour
    alpha : float or (k,) float
        Opacity of each pose, in (0, 1].
    lw, ms : float
        Link width and joint dot diameter, points.
    levels : int
        Opacity steps of the joints.

    Returns
    -------
    list of matplotlib artists
        The links' ``LineCollection``, then one ``Line2D`` of joint markers per opacity step used.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.colors import to_rgba
    from matplotlib.lines import Line2D

    P = chain.joint_positions(np.atleast_2d(np.asarray(angles, dtype=float)))
    a = np.broadcast_to(np.asarray(alpha, dtype=float), len(P))
    rgba = np.tile(to_rgba(color), (len(P), 1))
    rgba[:, 3] = a
    links = LineCollection(P, colors=rgba, linewidths=lw, capstyle="round", joinstyle="round", zorder=zorder)
    ax.add_collection(links, autolim=False)
    out: list = [links]
    step = np.maximum(np.ceil(a * levels), 1)  # step k holds opacities in ((k-1)/levels, k/levels], drawn at the mean
    for k in np.unique(step):
        J = P[step == k, :-1].reshape(-1, 2)
        dots = Line2D(J[:, 0], J[:, 1], ls="none", marker="o", ms=ms, color=color, alpha=float(a[step == k].mean()),
                      zorder=zorder)
        out.append(ax.add_line(dots))
    return out


def _iteration_axes(ax, chain) -> None:
    """What :func:`plot_iterations` shows whatever the result: the reach circle, the limits, the labels, the legend."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    R = chain.reach
    ax.add_patch(Circle((0, 0), R, fill=False, ls=":", color="0.6"))
    ax.set_xlim(-1.1 * R, 1.1 * R)
    ax.set_ylim(-1.1 * R, 1.1 * R)
    ax.set_aspect("equal")
    _label_xy(ax)
    # proxies: the legend does not depend on the result, so an app draws it once, in the background
    handles = [Line2D([], [], ls="none", marker="x", color="C3", ms=10, mew=2, label="target")]
    if chain.limits is not None:
        handles.insert(0, Patch(facecolor=LIMIT_COLOR, edgecolor=LIMIT_COLOR, alpha=0.3, lw=1.0, label="joint limits"))
    ax.legend(handles=handles, loc="lower left", fontsize=8)


def _iteration_title(result) -> str:
    return f"{len(result.history) - 1} iterations, error {result.error:.2g}"


def _draw_iterations(ax, chain, result, target, color="C0", every=1) -> None:
    """The chain after each recorded iteration (faded, in a few artists), the last one solid with its
    limit wedges, and the target."""
    H = result.history
    if H is None:
        raise IKError("plot_iterations: the result has no history; solve with record=True")
    idx = list(range(0, len(H), max(1, every)))
    if idx[-1] != len(H) - 1:
        idx.append(len(H) - 1)
    alpha = 0.12 + 0.88 * np.arange(1, len(idx) + 1) / len(idx)
    if len(idx) > 1:
        draw_poses(ax, chain, np.asarray(H)[idx[:-1]], color=color, alpha=alpha[:-1], lw=1.0)
    plot_chain(chain, H[idx[-1]], ax=ax, color=color, alpha=1.0, limits=True, lw=2.5)
    t = np.asarray(target, dtype=float)
    ax.plot(t[0], t[1], "x", color="C3", ms=10, mew=2)


def plot_iterations(chain, result, target, ax=None, color="C0", every=1, title=None):
    """The chain after each iteration of ``result`` (solved with ``record=True``), faded from light
    (first) to solid (last), and the target."""
    ax = _ax(ax)
    _iteration_axes(ax, chain)
    _draw_iterations(ax, chain, result, target, color, every)
    ax.set_title(title or _iteration_title(result))
    return ax


def _error_axes(ax, tol: float | None = 1e-6) -> None:
    """What :func:`plot_error_curves` shows whatever the results: a log scale, the tolerance, the labels."""
    from matplotlib.ticker import LogFormatter

    ax.set_yscale("log")
    # linear to 10 iterations, logarithmic after: Gauss-Newton's 5 iterations and CCD's 400 both stay readable
    from matplotlib.ticker import FixedLocator, ScalarFormatter

    ax.set_xscale("symlog", linthresh=10, linscale=1.0)
    ax.xaxis.set_major_locator(FixedLocator([0, 2, 4, 6, 8, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000]))
    ax.xaxis.set_minor_locator(FixedLocator([]))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    if tol:
        ax.axhline(tol, color="0.5", ls="--", lw=1)
    # plain "1e-06" labels: no mathtext needed to draw the ticks
    ax.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))
    ax.set_xlabel("iteration (linear to 10, logarithmic after)")
    ax.set_ylabel("end effector error")


#: Errors below this are drawn at it (a log axis cannot show 0).
ERROR_FLOOR = 1e-17


def _draw_error_curves(ax, results: dict, floor: float = ERROR_FLOOR, highlight: str | None = None) -> None:
    """One error curve per solver; ``highlight``'s thicker and on top (two solvers' curves often coincide)."""
    for name, r in results.items():
        e = np.maximum(np.asarray(r.errors), floor)
        top = name == highlight
        ax.plot(np.arange(len(e)), e, "-o", ms=4 if top else 2.5, lw=2.5 if top else 1.5, zorder=3 if top else 2,
                color=COLORS.get(name), label=f"{name} ({len(e) - 1})")


def _error_legend(ax, names, **kwargs):
    """A legend of solver names alone (proxies; no iteration counts), which an app draws once, in the background."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="-", marker="o", ms=2.5, color=COLORS.get(n), label=n) for n in names]
    return ax.legend(handles=handles, fontsize=8, **kwargs)


def plot_error_curves(results: dict, ax=None, tol: float | None = 1e-6):
    """Error per iteration, log scale, one line per method: ``results`` maps a name to an IKResult
    solved with ``record=True``."""
    ax = _ax(ax, (5, 3.5))
    _error_axes(ax, tol)
    _draw_error_curves(ax, results)
    ax.legend(fontsize=8)
    return ax


def plot_two_bone(l1, l2, target, ax=None):
    """Both law-of-cosines solutions of a two-link arm for one target, with the reachable annulus."""
    from matplotlib.patches import Circle

    from ..ik import PlanarChain, two_bone

    ax = _ax(ax)
    chain = PlanarChain([l1, l2])
    for bend, c in ((1, "C0"), (-1, "C2")):
        r = two_bone(l1, l2, target, bend=bend)
        plot_chain(chain, r.angles, ax=ax, color=c, label=f"bend {bend:+d}: {np.round(r.angles, 3).tolist()}")
    for rad in (abs(l1 - l2), l1 + l2):
        ax.add_patch(Circle((0, 0), rad, fill=False, ls=":", color="0.5"))
    ax.plot(*np.asarray(target, float)[:2], "x", color="C3", ms=10, mew=2)
    ax.legend(fontsize=8, loc="lower left")
    R = l1 + l2
    ax.set_xlim(-1.1 * R, 1.1 * R)
    ax.set_ylim(-1.1 * R, 1.1 * R)
    _label_xy(ax)
    return ax


def plot_path_trace(chain, path, trace, frame=None, ax=None, ghosts=8, pen_down=None):
    """The word's path, the part traced so far, and the arm at ``frame`` (default: the last), with a
    few faded earlier poses.

    Parameters
    ----------
    chain : PlanarChain
    path : (m, 2) float
    trace : PathTrace
    frame : int, optional
        0-based point to draw the arm at.
    pen_down : (m,) bool, optional
        :func:`coursekit.ik.word_pen_down`: the strokes are drawn bold and the pen moves between
        them faint and dotted, so the word reads as letters. Without it the whole path is one line.
    """
    ax = _ax(ax, (8, 5))
    k = len(path) - 1 if frame is None else int(frame)
    _path_axes(ax, path, pen_down)
    _draw_path_trace(ax, chain, path, trace, k, ghosts, pen_down)
    ax.set_title(_path_title(trace, k, len(path)))
    return ax


def _ink(path, pen_down) -> np.ndarray:
    return np.ones(len(path), dtype=bool) if pen_down is None else np.asarray(pen_down, dtype=bool)


def _pieces(Q, mask):
    # the samples where mask holds, as lines split by NaN (a NaN breaks a matplotlib line)
    Q = np.array(Q, dtype=float)
    Q[~mask] = np.nan
    return Q[:, 0], Q[:, 1]


def _path_axes(ax, path, pen_down) -> None:
    """What :func:`plot_path_trace` shows at every point of the path: the word (strokes and pen moves), the labels, the legend."""
    from matplotlib.lines import Line2D

    P = np.asarray(path)
    ink = _ink(P, pen_down)
    ax.plot(*_pieces(P, ink), "-", color="0.75", lw=3, solid_capstyle="round", label="the word's strokes")
    if not ink.all():
        ax.plot(*_pieces(P, ~ink), ":", color="0.7", lw=1, label="pen moves between strokes")
    _label_xy(ax)
    # the end effector's track is drawn later (it grows point by point): a proxy for it, so the
    # legend is complete now and an app draws it once, in the background
    handles = [*ax.get_lines(), Line2D([], [], color="C0", lw=2, solid_capstyle="round", label="end effector so far")]
    ax.legend(handles=handles, loc="lower left", fontsize=8)


def _path_title(trace, k: int, points: int) -> str:
    return f"point {k + 1} of {points}, error {trace.errors[k]:.1e}"


def _path_limits(chain, path, trace) -> tuple[np.ndarray, np.ndarray]:
    # frame the word and every pose of the arm along it, not the whole reach
    J = chain.joint_positions(trace.angles).reshape(-1, 2)
    P = np.asarray(path)
    return np.minimum(J.min(axis=0), P.min(axis=0)) - 0.15, np.maximum(J.max(axis=0), P.max(axis=0)) + 0.15


def _draw_path_trace(ax, chain, path, trace, k: int, ghosts: int = 8, pen_down=None, limits=None) -> None:
    """The end effector's track up to point ``k``, faded earlier poses, the arm at ``k`` and the view.

    ``limits``: :func:`_path_limits` of this trace, if already known (they depend on the trace only).
    """
    ink = _ink(path, pen_down)
    ee = chain.end_effector(trace.angles[: k + 1])
    ax.plot(*_pieces(ee, ink[: k + 1]), "-", color="C0", lw=2, solid_capstyle="round")
    if not ink.all():
        ax.plot(*_pieces(ee, ~ink[: k + 1]), ":", color="C0", lw=1)
    draw_poses(ax, chain, trace.angles[np.linspace(0, k, ghosts + 1)[:-1].astype(int)], color="0.6", alpha=0.25)
    plot_chain(chain, trace.angles[k], ax=ax, color="k")
    lo, hi = _path_limits(chain, path, trace) if limits is None else limits
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def ik_skinned_tube(target, pole=(0.0, 0.0, 1.0), asset=None):
    """Bend the two-bone skinned tube of chapter 06 with geometric 3D IK (:func:`coursekit.ik.skinned.two_bone_skinned`).

    Parameters
    ----------
    target, pole : (3,) float
    asset : SkinnedAsset, optional
        Default ``ck.data.tube(bones=2)`` (bones along +x from the origin).

    Returns
    -------
    asset, vertices, result : SkinnedAsset, (v, 3) float, IKResult
    """
    from .. import data
    from ..ik.skinned import two_bone_skinned

    if asset is None:
        asset = data.tube(bones=2)
    limb = two_bone_skinned(asset, target, pole)
    return asset, limb.vertices, limb.result


def draw_skinned_tube(ax, vertices, faces, result, target, lim: float = 4.5):
    """Draw a skinned leg into a 3D ``ax``: the mesh, the bones (``result.positions``) and the target.

    Returns
    -------
    list of matplotlib artists
    """
    V = np.asarray(vertices)
    surf = ax.plot_trisurf(V[:, 0], V[:, 1], V[:, 2], triangles=faces, color="C0", alpha=0.35, lw=0.1, edgecolor="0.3")
    P = result.positions
    bones = ax.plot(P[:, 0], P[:, 1], P[:, 2], "k-o", lw=2)
    t = np.asarray(target, float)
    mark = ax.scatter([t[0]], [t[1]], [t[2]], color="C3", marker="x", s=60)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    _tidy_3d(ax)
    ax.set_title(("reached" if result.converged else "out of reach") + f", error {result.error:.1e}")
    return [surf, *bones, mark]


def plot_skinned_tube(target, pole=(0.0, 0.0, 1.0), ax=None, asset=None):
    """Matplotlib 3D view of :func:`ik_skinned_tube`: the deformed mesh, the bones and the target."""
    import matplotlib.pyplot as plt

    asset, V, r = ik_skinned_tube(target, pole, asset)
    if ax is None:
        ax = plt.figure(figsize=(6, 5)).add_subplot(projection="3d")
    draw_skinned_tube(ax, V, asset.primitives[0].faces, r, target)
    return ax


# --------------------------------------------------------------------------------------------------
# the classic figures
# --------------------------------------------------------------------------------------------------


def _new_figure(figsize):
    from .figure import Figure

    return Figure(figsize=figsize)


def draw_jacobian_columns(ax, chain, angles, scale: float = 0.5) -> list:
    r"""Draw a planar arm and, at its end effector, each column of its Jacobian as a velocity arrow.

    Column i, :math:`J_i = \hat z \times (p_e - p_i)`, is the end effector's velocity per unit rate of
    joint i alone: perpendicular to the lever arm from joint i to the end effector (drawn dashed in
    the same colour) and as long as that lever arm.

    Parameters
    ----------
    ax : matplotlib Axes
    chain : PlanarChain
    angles : (n,) float
    scale : float
        Arrow length per unit of velocity (plot units per (unit length / rad)).

    Returns
    -------
    list of matplotlib artists
    """
    P = chain.joint_positions(angles)
    J = chain.jacobian(angles)
    e = P[-1]
    out = [*ax.plot(P[:, 0], P[:, 1], "-", color="k", lw=2.5, solid_capstyle="round"),
           *ax.plot(P[:-1, 0], P[:-1, 1], "o", color="k", ms=5)]
    for i in range(chain.n):
        c = f"C{i % 10}"
        out += ax.plot([P[i, 0], e[0]], [P[i, 1], e[1]], "--", color=c, lw=1)
        out.append(ax.annotate("", xy=e + scale * J[:, i], xytext=e,
                               arrowprops=dict(arrowstyle="-|>", color=c, lw=2, mutation_scale=14)))
        out.append(ax.text(*(e + 1.08 * scale * J[:, i]), f"$J_{i}$", color=c, fontsize=11, ha="center", va="center"))
        out += ax.plot([], [], "-", color=c, lw=2, label=f"joint {i}: lever arm (dashed) and column $J_{i}$")
    out += ax.plot(*e, "o", color="C3", ms=6, label="end effector")
    tips = e + scale * J.T
    pts = np.vstack([P, tips])
    lo, hi = pts.min(axis=0) - 0.25, pts.max(axis=0) + 0.25
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    # below the axes: inside, it would cover whichever arrow points at its corner
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    _label_xy(ax)
    return out


def plot_jacobian_columns(chain, angles, scale: float = 0.5):
    """:func:`draw_jacobian_columns` in a new Figure, titled with the matrix's singular values."""
    from .figure import Figure

    fig = Figure(figsize=(6.5, 5.6), layout="constrained")  # the layout makes room for the legend below
    ax = fig.subplots()
    draw_jacobian_columns(ax, chain, angles, scale)
    sv = np.linalg.svd(chain.jacobian(angles), compute_uv=False)
    ax.set_title(f"columns of J at the end effector (scaled by {scale:.2g}); singular values {np.round(sv, 3)}",
                 fontsize=9)
    return fig


def plot_fabrik_passes(chain, angles, target, iterations: int = 2):
    r"""FABRIK's passes drawn as in Aristidou and Lasenby (2011, figure 1), one panel per stage.

    Panel 1: the chain and the target. Then, per iteration, the positions after the forward pass
    (the end effector moved onto the target, each joint dragged to its link's length from the next,
    so the base leaves its place) and after the backward pass (the base put back, each joint dragged
    from the previous one). The stage before is drawn faint in every panel.

    Parameters
    ----------
    chain : PlanarChain
    angles : (n,) float
        The start.
    target : (2,) float
    iterations : int
        How many forward-and-backward iterations to draw (1 to 3).

    Returns
    -------
    Figure
    """
    from ..ik import fabrik_passes

    if iterations not in (1, 2, 3):
        raise IKError(f"iterations: {iterations!r}; draw 1, 2 or 3 FABRIK iterations")
    t = np.asarray(target, dtype=float)
    stages = [("start: chain and target", chain.joint_positions(angles))]
    for k in range(iterations):
        F, B = fabrik_passes(stages[-1][1], t)
        stages += [(f"iteration {k + 1}, forward pass", F), (f"iteration {k + 1}, backward pass", B)]
    # at most three panels a row: five in one row would be shrunk to a third of their size in a notebook
    cols = min(3, len(stages))
    rows = -(-len(stages) // cols)
    fig = _new_figure((3.3 * cols, 2.9 * rows))
    grid = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False).ravel())
    axes, spare = grid[:len(stages)], grid[len(stages):]
    allp = np.vstack([p for _, p in stages] + [t[None]])
    lo, hi = allp.min(axis=0) - 0.3, allp.max(axis=0) + 0.3
    for j, (ax, (title, Q)) in enumerate(zip(axes, stages)):
        if j:
            prev = stages[j - 1][1]
            ax.plot(prev[:, 0], prev[:, 1], "-o", color="0.75", lw=1.5, ms=4, label="stage before")
        forward = "forward" in title
        col = "C1" if forward else "C0"
        ax.plot(Q[:, 0], Q[:, 1], "-o", color=col, lw=2.5, ms=5, label="joints $p_i$")
        for i, q in enumerate(Q):
            ax.annotate(f"$p_{i}$", q, textcoords="offset points", xytext=(5, 5), fontsize=9, color=col)
        ax.plot(*t, "x", color="C3", ms=10, mew=2, label="target t")
        ax.plot(0, 0, "s", color="k", ms=6, mfc="none", label="base $p_0$ (fixed)")
        err = float(np.linalg.norm(Q[-1] - t))
        ax.set_title(f"{title}\n$|p_n - t|$ = {err:.2g}", fontsize=10)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        _label_xy(ax)
    if not len(spare):
        axes[-1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    if len(spare):
        # the key in the middle of the empty slot, clear of every chain; the slot's axes go
        box = spare[0].get_position()
        for ax in spare:
            ax.remove()
        fig.legend(*axes[-1].get_legend_handles_labels(), fontsize=10, loc="center",
                   bbox_to_anchor=(box.x0 + box.width / 2, box.y0 + box.height / 2))
    return fig


def draw_dh_frames(ax, chain, q, axis_length: float | None = None, labels: bool = True) -> list:
    r"""Draw the frames 0..n of a Denavit-Hartenberg chain on a 3D axes: the links between the frame
    origins, and each frame's x (red), y (green) and z (blue) axes.

    In the classic convention joint i turns about :math:`z_{i-1}`; in the modified one about
    :math:`z_i` (:class:`coursekit.ik.DHChain`). A link with :math:`a = 0` and :math:`d = 0` puts two
    frames on the same origin, turned by :math:`\alpha`.

    Parameters
    ----------
    ax : a 3D matplotlib Axes
    chain : DHChain
    q : (n,) float
        Joint values, radians.
    axis_length : float, optional
        Length of the drawn axes; default a tenth of the chain's reach.
    labels : bool
        Write each frame's number next to its origin.

    Returns
    -------
    list of matplotlib artists
    """
    from .rotations import draw_frame

    F = chain.forward_kinematics(q)
    o = F[:, :3, 3]
    s = 0.1 * chain.reach if axis_length is None else float(axis_length)
    out = [*ax.plot(o[:, 0], o[:, 1], o[:, 2], "-", color="0.3", lw=3, alpha=0.6),
           *ax.plot(o[:, 0], o[:, 1], o[:, 2], "o", color="k", ms=4)]
    for i, T in enumerate(F):
        out += draw_frame(ax, T[:3, :3], T[:3, 3], scale=s, labels=None, linewidth=1.8)
        if labels:
            out.append(ax.text(*(T[:3, 3] + 0.35 * s), f"{i}", fontsize=9, color="k"))
    lo, hi = o.min(axis=0) - s, o.max(axis=0) + s
    c, r = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    _tidy_3d(ax)
    return out


def plot_dh_frames(chain, poses: dict, axis_length: float | None = None):
    """One 3D panel of :func:`draw_dh_frames` per named pose (``{"home, q = 0": q0, ...}``).

    Returns
    -------
    Figure
    """
    fig = _new_figure((5.2 * len(poses), 5))
    for k, (name, q) in enumerate(poses.items()):
        ax = fig.add_subplot(1, len(poses), k + 1, projection="3d")
        draw_dh_frames(ax, chain, q, axis_length)
        p = chain.end_effector(q)
        ax.set_title(f"{name}\nend effector {np.round(p, 4).tolist()} m\n(x red, y green, z blue; "
                     f"{chain.convention} DH)", fontsize=9)
        ax.view_init(elev=20, azim=-60)
    fig.tight_layout()
    return fig


def plot_limb_reach(skeleton, target, poles: dict, limb=("l_shoulder", "l_elbow", "l_hand"),
                    show=("spine", "chest", "neck", "head", "l_shoulder", "l_elbow", "l_hand", "r_shoulder")):
    r"""The humanoid reaching with one arm (:func:`coursekit.ik.two_bone_limb`), one 3D panel per pole.

    Each panel shows the upper body (grey), the solved arm (colour) and where the arm was in the base
    pose (dashed), the target, the pole vector drawn from the shoulder, and the bend plane: the
    triangle shoulder-elbow-hand, which contains the pole's direction. Display axes: the course's y
    (up) is drawn vertical.

    Parameters
    ----------
    skeleton : Skeleton
        ``ck.data.humanoid()`` (anything with ``hierarchy`` and ``base_pose``).
    target : (3,) float
        World position for the hand, metres.
    poles : dict of str to (3,) float
        Panel title to pole direction.
    limb : (str, str, str)
        The upper, lower and end joints.
    show : sequence of str
        The joints drawn (default the chest, head and shoulders, so the arm is large enough to see its bend).

    Returns
    -------
    Figure
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..hierarchy import forward_kinematics
    from ..ik import two_bone_limb
    h, base = skeleton.hierarchy, skeleton.base_pose
    t = np.asarray(target, dtype=float)
    fig = _new_figure((4.4 * len(poles), 4.8))
    idx = [h.index(n) for n in limb]
    keep = {h.index(n) for n in show}
    bones = [(int(h.parents[c]), c) for c in sorted(keep) if h.parents[c] in keep]
    rest = forward_kinematics(h, base.matrices())[idx, :3, 3]

    def yup(v):
        v = np.asarray(v, dtype=float)
        return v[..., 0], v[..., 2], v[..., 1]

    for k, (name, pole) in enumerate(poles.items()):
        ax = fig.add_subplot(1, len(poles), k + 1, projection="3d")
        L = two_bone_limb(h, base, *limb, target=t, pole=pole)
        W = L.world[:, :3, 3]
        seg = np.array([p for a, b in bones for p in (W[a], W[b], np.full(3, np.nan))])
        ax.plot(*yup(seg), "-", color="0.55", lw=2)
        ax.plot(*yup(W[sorted(keep)]), "o", color="0.55", ms=3)
        ax.plot(*yup(rest), "--", color="0.4", lw=1, label="arm in the base pose")
        P = W[idx]
        ax.plot(*yup(P), "-o", color="C0", lw=3.5, ms=5, label="solved arm")
        ax.add_collection3d(Poly3DCollection([np.column_stack(yup(P))], facecolor="C0", alpha=0.2,
                                             edgecolor="C0", linestyle=":"))
        pv = np.asarray(pole, dtype=float)
        pv = 0.25 * pv / np.linalg.norm(pv)
        ax.quiver(*yup(P[0]), *yup(pv), color="C2", lw=2, arrow_length_ratio=0.25)
        ax.plot([], [], "-", color="C2", lw=2, label="pole vector (from the shoulder)")
        ax.plot(*yup(t), "x", color="C3", ms=10, mew=2.5, label="target")
        pts = np.vstack([W[sorted(keep)], rest, t[None], (P[0] + pv)[None]])
        c, r = (pts.min(axis=0) + pts.max(axis=0)) / 2, float(np.ptp(pts, axis=0).max()) / 2 + 0.03
        ax.set_proj_type("ortho")
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[2] + r, c[2] - r)  # plot axes (x, z, y): z runs the other way, else a mirror image
        ax.set_zlim(c[1] - r, c[1] + r)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x")
        ax.set_ylabel("z")
        ax.set_zlabel("y")
        ax.view_init(elev=18, azim=-48)
        _tidy_3d(ax, nbins=3, labelsize=8)  # three ticks: room for labels a student can read
        ax.set_title(f"{name}\n{L.result.reason}, error {L.result.error:.1e} (y up)", fontsize=9)
    # tight_layout does not see 3D axis labels: leave room for each panel's vertical label explicitly
    fig.subplots_adjust(left=0.0, right=0.96, bottom=0.12, top=0.9, wspace=0.12)
    for ax in fig.axes:
        ax.patch.set_alpha(0.0)  # a panel's background would hide the label of the panel on its left
    fig.legend(*fig.axes[0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=8)
    return fig
