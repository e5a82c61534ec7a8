r"""Figures of chapter 02b, rotations and quaternions: frames, a gimbal in and out of lock, blends of q and -q,
and the angular speed of slerp against nlerp, measured.

Conventions are coursekit's (:mod:`coursekit.transforms`): column vectors, right-handed axes, radians in
the functions (degrees only where a name or a label says so), quaternions :math:`(w, x, y, z)`. Axes are
coloured x red, y green, z blue, as in the skeleton figures.

The gimbal is the one of Euler order ``"xyz"`` (:func:`coursekit.transforms.quat_from_euler`), whose
matrix is :math:`R = R_z(\gamma)\,R_y(\beta)\,R_x(\alpha)`. Read from the outside in, it is three nested
rings: the outer one turns by :math:`\gamma` about the fixed :math:`z`, the middle one, carried by it,
turns by :math:`\beta` about its own :math:`y`, and the inner one, carried by both, turns by
:math:`\alpha` about its own :math:`x`, which is the object's :math:`x`. Their axes in the world,
:func:`gimbal_axes`, span all directions of turning except when :math:`\cos\beta = 0`: then the inner
axis lies along the outer one and a degree of freedom is gone (gimbal lock).

Every figure here is a :class:`coursekit.viz.figure.Figure` made without pyplot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ShapeError
from ..transforms import (
    quat_angle,
    quat_from_axis_angle,
    quat_from_euler,
    quat_nlerp,
    quat_normalize,
    quat_slerp,
    quat_to_matrix,
)
from .figure import Figure, title_text

__all__ = [
    "AXIS_COLORS",
    "gimbal_axes",
    "interpolation_speeds",
    "blend_turn",
    "draw_frame",
    "draw_gimbal",
    "plot_axis_angle",
    "plot_gimbal",
    "plot_sign_fix",
    "plot_interpolation_speed",
]

#: Colours of the x, y and z axes (and of the rings turning about them).
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_IMAGE_COLOR = "tab:purple"


def _angles3(angles: ArrayLike, batched: bool = False) -> np.ndarray:
    a = np.asarray(angles, dtype=np.float64)
    if (a.shape[-1:] != (3,) if batched else a.shape != (3,)) or not np.all(np.isfinite(a)):
        shape = ", shape (..., 3)" if batched else ""
        got = a.tolist() if a.size <= 12 else f"shape {a.shape} with {int(np.sum(~np.isfinite(a)))} non-finite"
        raise ShapeError(f"angles: expected three finite Euler angles (alpha, beta, gamma) in radians{shape}, got {got}")
    return a


# --------------------------------------------------------------------------------------------------
# what the figures measure
# --------------------------------------------------------------------------------------------------


def gimbal_axes(angles: ArrayLike) -> np.ndarray:
    r"""The world directions of the three gimbal axes of Euler order ``"xyz"``, as the columns of a 3x3 matrix.

    For :math:`R = R_z(\gamma) R_y(\beta) R_x(\alpha)` the outer ring turns about :math:`e_z`, the middle
    about :math:`R_z e_y`, the inner about :math:`R_z R_y e_x` (the object's own :math:`x`). A small
    change of the three angles turns the object with angular velocity
    :math:`\omega = \dot\gamma\,a_\text{outer} + \dot\beta\,a_\text{middle} + \dot\alpha\,a_\text{inner}`,
    so these columns are the map from angle rates to angular velocity, with
    :math:`\det = -\cos\beta`: at :math:`\beta = \pm 90°` it has rank 2.

    Parameters
    ----------
    angles : (..., 3) float
        :math:`(\alpha, \beta, \gamma)` in radians, about x, y, z.

    Returns
    -------
    axes : (..., 3, 3) float
        Columns: outer (z), middle (y), inner (x) axis, unit vectors in world coordinates.
    """
    a = _angles3(angles, batched=True)
    beta, gamma = a[..., 1], a[..., 2]
    rz = quat_to_matrix(quat_from_axis_angle([0.0, 0.0, 1.0], gamma))
    ry = quat_to_matrix(quat_from_axis_angle([0.0, 1.0, 0.0], beta))
    outer = np.broadcast_to([0.0, 0.0, 1.0], rz.shape[:-1])
    return np.stack([outer, rz[..., :, 1], (rz @ ry)[..., :, 0]], axis=-1)


def interpolation_speeds(a: ArrayLike, b: ArrayLike, samples: int = 401) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Angular speed of slerp and of nlerp from ``a`` to ``b``, measured on samples (not from a formula).

    Both paths are sampled at ``samples`` values of :math:`t \in [0, 1]`; the speed on each step is the
    rotation angle between neighbouring samples, :func:`coursekit.transforms.quat_angle`, divided by the
    step :math:`\Delta t`.

    Parameters
    ----------
    a, b : (4,) float
        Unit quaternions (the shorter arc is taken).
    samples : int
        At least 3.

    Returns
    -------
    t : (samples - 1,) float
        Midpoints of the steps.
    slerp, nlerp : (samples - 1,) float
        Radians of rotation per unit of t.
    """
    if int(samples) < 3:
        raise ShapeError(f"samples: need at least 3 to measure a speed, got {samples}")
    t = np.linspace(0.0, 1.0, int(samples))
    dt = np.diff(t)
    out = []
    for path in (quat_slerp, quat_nlerp):
        q = path(a, b, t)
        out.append(quat_angle(q[:-1], q[1:]) / dt)
    return 0.5 * (t[:-1] + t[1:]), out[0], out[1]


def blend_turn(a: ArrayLike, b: ArrayLike, t: ArrayLike, shortest: bool) -> tuple[np.ndarray, np.ndarray]:
    r"""How far the normalized blend :math:`(1-t)a + tb` has turned from ``a``, and its length before normalizing.

    The turn is accumulated along the samples (the sum of the rotation angles between neighbours), so a
    path that goes the long way round reads more than 180 degrees.

    Parameters
    ----------
    a, b : (4,) float
        Unit quaternions.
    t : (n,) float
        Increasing parameters starting at 0.
    shortest : bool
        Flip ``b`` first when :math:`a\cdot b < 0` (the sign fix).

    Returns
    -------
    turned : (n,) float
        Radians turned from ``a`` up to each sample.
    length : (n,) float
        :math:`\lVert (1-t)\,a + t\,b \rVert` (with ``b`` flipped when ``shortest`` flips it).
    """
    a, b = quat_normalize(a, "a"), quat_normalize(b, "b")
    t = np.asarray(t, dtype=np.float64)
    if shortest and float(a @ b) < 0:
        b = -b
    raw = (1.0 - t)[:, None] * a + t[:, None] * b
    length = np.linalg.norm(raw, axis=1)
    q = quat_nlerp(a, b, t, shortest=False)
    turned = np.concatenate([[0.0], np.cumsum(quat_angle(q[:-1], q[1:]))])
    return turned, length


# --------------------------------------------------------------------------------------------------
# drawing helpers (3D axes)
# --------------------------------------------------------------------------------------------------


def _clean_3d(ax, lim: float = 1.1, elev: float = 22.0, azim: float = -58.0) -> None:
    """Equal axes, no ticks or panes (nothing to overlap or clip), a fixed view."""
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1, 1, 1))
    ax.set_axis_off()
    ax.view_init(elev=elev, azim=azim)


def _clearest_view(ax, points: np.ndarray, elevs=(20.0, 35.0, 50.0), azims=tuple(range(-150, 180, 15))):
    """The ``(elev, azim)`` among a few whose projection keeps ``points`` (label anchors) farthest apart.

    Labels at fixed 3D points collide in some views (an image axis seen end-on beside a world
    axis); the view that maximizes the smallest projected distance between any two keeps them apart.
    Ties go to the first candidate, so the choice is repeatable.
    """
    from mpl_toolkits.mplot3d import proj3d

    best, view = -1.0, (elevs[0], float(azims[0]))
    for elev in elevs:
        for azim in azims:
            ax.view_init(elev=elev, azim=azim)
            x, y, _ = proj3d.proj_transform(*np.asarray(points, dtype=np.float64).T, ax.get_proj())
            p = np.column_stack([x, y])
            d = np.linalg.norm(p[:, None] - p[None], axis=-1)
            gap = float(d[np.triu_indices(len(p), 1)].min())
            if gap > best + 1e-12:
                best, view = gap, (elev, float(azim))
    return view


def draw_frame(ax, R: ArrayLike, origin: ArrayLike = (0.0, 0.0, 0.0), scale: float = 1.0, labels=("x", "y", "z"),
               alpha: float = 1.0, linewidth: float = 2.5) -> list:
    """Draw the columns of the rotation ``R`` as arrows from ``origin`` (x red, y green, z blue) on 3D axes.

    Returns
    -------
    list of matplotlib artists
    """
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3):
        raise ShapeError(f"R: expected a 3x3 rotation matrix, got shape {R.shape}")
    o = np.asarray(origin, dtype=np.float64)
    out = []
    for k in range(3):
        d = scale * R[:, k]
        out.append(ax.quiver(*o, *d, color=AXIS_COLORS[k], alpha=alpha, linewidth=linewidth, arrow_length_ratio=0.12))
        if labels and labels[k]:
            out.append(ax.text(*(o + 1.12 * d), labels[k], color=AXIS_COLORS[k], alpha=alpha, fontsize=10,
                               ha="center", va="center"))
    return out


def _circle(normal: np.ndarray, radius: float, n: int = 97) -> np.ndarray:
    """``(n, 3)`` points of the circle of ``radius`` about the origin, perpendicular to ``normal``."""
    normal = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    s = np.linspace(0.0, 2.0 * np.pi, n)
    return radius * (np.outer(np.cos(s), u) + np.outer(np.sin(s), v))


#: The gimbal's rings from the outside in: legend label, colour, radius, line width.
_RINGS = (
    ("outer ring, about z (gamma)", AXIS_COLORS[2], 1.0, 4.0),
    ("middle ring, about y (beta)", AXIS_COLORS[1], 0.82, 3.4),
    ("inner ring, about x (alpha)", AXIS_COLORS[0], 0.64, 2.8),
)


def draw_gimbal(ax, angles: ArrayLike) -> list:
    r"""Draw the three rings of Euler order ``"xyz"`` and the object they carry, on 3D axes.

    Each ring is drawn in the plane perpendicular to the axis it turns about, with that axis as a
    dashed axle: outer (about :math:`z`) blue, middle (about :math:`y`) green, inner (about :math:`x`)
    red. The object, a small dart, is drawn in its own frame :math:`R = R_z R_y R_x`, over the rings.
    The axes' limits are left as they are: set them (:func:`plot_gimbal` fixes them at :math:`\pm 0.95`).

    Returns
    -------
    list of matplotlib artists
    """
    from mpl_toolkits.mplot3d.art3d import Line3D, Poly3DCollection

    angles = _angles3(angles)
    axes = gimbal_axes(angles)
    out = []
    for k, (name, color, radius, width) in enumerate(_RINGS):
        a = axes[:, k]
        ring = _circle(a, radius)
        axle = np.outer([-1.12 * radius, 1.12 * radius], a)
        # added as artists, not with ax.plot: its data-limit bookkeeping (about 4 ms of an app's frame
        # for the six lines) is of no use to axes whose limits are set
        out += [ax.add_artist(Line3D(*ring.T, color=color, linewidth=width, label=name)),
                ax.add_artist(Line3D(*axle.T, color=color, linewidth=1.2, linestyle="--"))]
    R = quat_to_matrix(quat_from_euler(angles, "xyz"))
    # a dart: nose along the object's x, wings along its y, a fin along its z
    body = np.array([[0.5, 0, 0], [-0.3, 0.28, 0], [-0.18, 0, 0], [-0.3, -0.28, 0]]) @ R.T
    fin = np.array([[-0.05, 0, 0], [-0.3, 0, 0.2], [-0.3, 0, 0]]) @ R.T
    faces = [ax.add_collection3d(Poly3DCollection([body], facecolor="0.35", edgecolor="k", alpha=0.85), autolim=False),
             ax.add_collection3d(Poly3DCollection([fin], facecolor="0.6", edgecolor="k", alpha=0.9), autolim=False)]
    _stack_by_depth(ax, faces)
    return out + faces


def _stack_by_depth(ax, collections) -> None:
    """Give 3D ``collections`` the z-orders mplot3d's draw gives them: farthest lowest, all above the axes' lines.

    A full draw of the axes assigns these anyway; setting them here makes an app's frame, whose
    artists are drawn in z-order over a cached background (:class:`~coursekit.viz.widgets.live.LiveFigure`),
    stack the faces the same way.
    """
    ax.M = ax.get_proj()  # what the axes' draw sets first; the faces' depths are measured with it
    lowest = max(axis.get_zorder() for axis in (ax.xaxis, ax.yaxis, ax.zaxis)) + 1
    for k, c in enumerate(sorted(collections, key=lambda c: c.do_3d_projection(), reverse=True)):
        c.set_zorder(lowest + k)


# --------------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------------


def plot_axis_angle(axis: ArrayLike = (0.3, 0.5, 1.0), angle: float = np.radians(100.0), v: ArrayLike = (1.0, 0.0, -0.3)):
    r"""The rotation by ``angle`` about ``axis``: the world frame, its image (the columns of R), and one vector turned.

    The vector ``v`` (grey) sweeps a circle about the axis (dotted) to :math:`R v` (purple).

    Returns
    -------
    Figure
    """
    n = np.asarray(axis, dtype=np.float64)
    q = quat_from_axis_angle(n, angle)
    R = quat_to_matrix(q)
    v = np.asarray(v, dtype=np.float64)
    fig = Figure(figsize=(5.2, 4.6), layout="constrained")
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    draw_frame(ax, np.eye(3), alpha=0.35, labels=("x", "y", "z"), linewidth=1.5)
    draw_frame(ax, R, labels=("Rx", "Ry", "Rz"))
    u = n / np.linalg.norm(n)
    ax.plot(*np.outer([-1.2, 1.2], u).T, color="k", linestyle="--", linewidth=1.2, label=r"axis $\hat n$")
    s = np.linspace(0.0, angle, 60)
    arc = 0.75 * quat_to_matrix(quat_from_axis_angle(n, s)) @ v
    ax.plot(*arc.T, color=_IMAGE_COLOR, linestyle=":", linewidth=1.8, label=r"$v$ turning to $Rv$")
    ax.quiver(0, 0, 0, *(0.75 * v), color="0.3", linewidth=2, arrow_length_ratio=0.15)
    ax.quiver(0, 0, 0, *(0.75 * R @ v), color=_IMAGE_COLOR, linewidth=2, arrow_length_ratio=0.15)
    ax.text(*(0.85 * v), "v", color="0.3", fontsize=10)
    ax.text(*(0.85 * R @ v), "Rv", color=_IMAGE_COLOR, fontsize=10)
    elev, azim = _clearest_view(ax, np.vstack([1.12 * np.eye(3), 1.12 * R.T, 0.85 * v, 0.85 * R @ v, 1.2 * u]))
    _clean_3d(ax, 1.0, elev=elev, azim=azim)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{np.degrees(angle):.0f} degrees about n = {np.round(u, 2).tolist()}\n"
                 "faint: x, y, z; bold: the columns of R", fontsize=9)
    return fig


def plot_gimbal(angles: ArrayLike = (0.0, 0.0, 0.0), fig=None):
    r"""A gimbal of Euler order ``"xyz"`` at ``angles``, and how much turning freedom its rings span.

    Left, the rings and the object (:func:`draw_gimbal`). Right, :math:`|\det|` of the three ring axes
    (:func:`gimbal_axes`), measured for every :math:`\beta` with this :math:`\alpha, \gamma`, and the
    current :math:`\beta` marked: where it is 0 the inner axis lies along the outer one and only two
    directions of turning are left.

    Parameters
    ----------
    angles : (3,) float
        :math:`(\alpha, \beta, \gamma)` in radians.
    fig : Figure, optional
        Drawn into (cleared) instead of a new one.

    Returns
    -------
    Figure
    """
    angles = _angles3(angles)
    fig = _gimbal_canvas(fig)
    _draw_gimbal_state(fig.axes, angles)
    return fig


#: Room for the gimbal panel's title: two lines of the same size as the ones a state writes there.
_GIMBAL_TITLE_ROOM = "alpha = -180, beta = -180, gamma = -180 degrees\ninner axis 90 degrees from the outer axis"


def _gimbal_canvas(fig=None):
    """:func:`plot_gimbal`'s figure with what no angle changes: both panels, the legend, the lock marks, the labels.

    A widget keeps it and draws each state over it with :func:`_draw_gimbal_state`. The gimbal
    panel's title changes with every state, so it is written by the state as a text of its own; the
    title here is that text's transparent stand-in, which gives it its room in the layout.
    """
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullLocator

    if fig is None:
        fig = Figure(figsize=(9.0, 4.2), layout="constrained")
    else:
        fig.clear()
    grid = fig.add_gridspec(1, 2, width_ratios=(1.15, 1.0))
    ax = fig.add_subplot(grid[0, 0], projection="3d")
    _clean_3d(ax, 0.95)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # hidden axes: no ticks to place, nor for a frame to compare
        axis.set_major_locator(NullLocator())
    # proxies for the rings: the legend is drawn once, and no ring reaches its corner of the panel
    rings = [Line2D([], [], color=color, linewidth=width, label=name) for name, color, _, width in _RINGS]
    ax.legend(handles=rings, loc="upper left", fontsize=7, bbox_to_anchor=(-0.05, 1.02))
    ax.set_title(_GIMBAL_TITLE_ROOM, fontsize=9, alpha=0.0)
    ax2 = fig.add_subplot(grid[0, 1])
    for lock in (-90, 90):
        ax2.axvline(lock, color="0.6", linewidth=1, linestyle=":")
        ax2.text(lock, 1.06, "lock", ha="center", fontsize=8, color="0.4")
    ax2.set_xlim(-180, 180)
    ax2.set_ylim(-0.02, 1.15)
    ax2.set_xticks(np.arange(-180, 181, 90))
    ax2.set_xlabel("middle angle beta (degrees)")
    ax2.set_ylabel("|det| of the three ring axes (measured)")
    ax2.grid(alpha=0.3)
    ax2.set_title("turning freedom the rings span; 0: two rings share an axis", fontsize=9)
    return fig


def _draw_gimbal_state(axes, angles: np.ndarray) -> None:
    r"""Draw the gimbal at ``angles`` (radians) and its measured :math:`|\det|` into :func:`_gimbal_canvas`'s panels."""
    ax, ax2 = axes
    draw_gimbal(ax, angles)
    axes_now = gimbal_axes(angles)
    between = float(np.degrees(np.arccos(np.clip(abs(axes_now[:, 0] @ axes_now[:, 2]), 0.0, 1.0))))
    a_deg = np.degrees(angles)
    title_text(ax, f"alpha = {a_deg[0]:.0f}, beta = {a_deg[1]:.0f}, gamma = {a_deg[2]:.0f} degrees\n"
                                       f"inner axis {between:.0f} degrees from the outer axis")
    betas = np.linspace(-np.pi, np.pi, 361)
    sweep = np.stack(np.broadcast_arrays(angles[0], betas, angles[2]), axis=-1)
    dets = np.abs(np.linalg.det(gimbal_axes(sweep)))
    ax2.plot(np.degrees(betas), dets, color="tab:green")
    now = abs(float(np.linalg.det(axes_now)))
    ax2.plot([a_deg[1]], [now], "o", color="k", markersize=7)
    beta_now = (a_deg[1] + 180.0) % 360.0 - 180.0
    ax2.annotate(f"now {now:.2f}", (beta_now, now), xytext=(8, 8) if beta_now < 120 else (-62, -16), textcoords="offset points",
                 fontsize=9)


def plot_sign_fix(a: ArrayLike | None = None, b: ArrayLike | None = None, samples: int = 201):
    r"""Blending two quaternions of opposite sign: the long way round, and the collapse of q with -q.

    Left, the angle the normalized blend :math:`(1-t)a + tb` has turned from ``a`` (measured,
    :func:`blend_turn`), with and without the sign fix. Right, the blend's length before normalizing:
    without the fix it sags, and for ``a`` blended with ``-a`` (the same rotation) it reaches 0 at
    :math:`t = 1/2`, where the normalized blend is undefined.

    Parameters
    ----------
    a, b : (4,) float, optional
        Default: 20 degrees about z, and 120 degrees about z stored with the negative sign
        (:math:`a \cdot b < 0`, as a file or a product can deliver it).

    Returns
    -------
    Figure
    """
    a = quat_from_axis_angle([0, 0, 1.0], np.radians(20.0)) if a is None else quat_normalize(a, "a")
    b = -quat_from_axis_angle([0, 0, 1.0], np.radians(120.0)) if b is None else quat_normalize(b, "b")
    t = np.linspace(0.0, 1.0, int(samples))
    naive, naive_len = blend_turn(a, b, t, shortest=False)
    fixed, fixed_len = blend_turn(a, b, t, shortest=True)
    opposite = np.abs(1.0 - 2.0 * t)  # |(1-t) a + t (-a)|, exactly
    fig = Figure(figsize=(9.0, 3.5), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(t, np.degrees(naive), color="tab:red", label=f"as stored (a.b = {float(a @ b):.2f}): {np.degrees(naive[-1]):.0f} deg")
    ax1.plot(t, np.degrees(fixed), color="tab:blue", label=f"b flipped first: {np.degrees(fixed[-1]):.0f} deg")
    ax1.set_xlabel("t")
    ax1.set_ylabel("turned from a (degrees)")
    ax1.set_title("the same two rotations, two paths", fontsize=9)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="upper left")
    ax2.plot(t, naive_len, color="tab:red", label="a, b as stored")
    ax2.plot(t, fixed_len, color="tab:blue", label="a, b flipped first")
    ax2.plot(t, opposite, color="k", linestyle="--", label="a and -a: collapses to 0")
    ax2.set_xlabel("t")
    ax2.set_ylabel("|(1 - t) a + t b| before normalizing")
    ax2.set_ylim(-0.03, 1.08)
    ax2.set_title("length of the blend", fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower left")
    return fig


def plot_interpolation_speed(degrees: ArrayLike = (60.0, 120.0, 170.0), axis: ArrayLike = (1.0, 2.0, 2.0),
                             samples: int = 401):
    """Angular speed over t of slerp (solid) and nlerp (dashed) between two keys, measured on samples.

    For each angle in ``degrees`` the keys are the identity and the rotation by that angle about
    ``axis``; the speeds come from :func:`interpolation_speeds`. Slerp's lines are flat at the angle
    between the keys; nlerp's are not: slow at the ends, fast in the middle, more so the larger the angle.

    Returns
    -------
    Figure
    """
    fig = Figure(figsize=(6.4, 3.9), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    a = np.array([1.0, 0.0, 0.0, 0.0])
    for k, d in enumerate(np.atleast_1d(np.asarray(degrees, dtype=np.float64))):
        b = quat_from_axis_angle(axis, np.radians(d))
        t, s, n = interpolation_speeds(a, b, samples)
        ax.plot(t, np.degrees(s), color=f"C{k}", linewidth=2, label=f"slerp, keys {d:.0f} deg apart")
        ax.plot(t, np.degrees(n), color=f"C{k}", linewidth=1.6, linestyle="--", label=f"nlerp, keys {d:.0f} deg apart")
    ax.set_xlabel("t")
    ax.set_ylabel("angular speed (degrees per unit of t)")
    ax.set_xlim(0, 1)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="lower center")
    ax.set_title("measured: rotation angle between neighbouring samples / step", fontsize=9)
    return fig
