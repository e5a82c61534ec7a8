r"""Figures of chapters 08 and 09: complex and dual numbers, and the candy wrapper measured.

The candy-wrapper experiment: a cylinder of radius r along +x with two bones (``ck.data.tube``), the
joint in the middle, smooth weights. The child bone is twisted about the bone axis (or bent about z)
and the mesh is skinned with LBS and with DQS. Two numbers tell the story:

- the **middle ring's radius** (the ring at the joint, weights 1/2 and 1/2): with LBS each of its
  vertices goes to the midpoint of :math:`v` and :math:`R_\theta v`, at distance
  :math:`|\cos(\theta/2)|\,r` from the axis (0 at 180 degrees: the candy wrapper); DQS rotates it by
  :math:`\theta/2`, radius exactly :math:`r`;
- the **volume** of the closed mesh, :math:`V = \frac16\sum_f a_f\cdot(b_f\times c_f)`.

Computations are functions here (so the lesson, the widget and the tests use the same numbers);
the ``plot_*`` functions draw them with matplotlib, :func:`show_candy` in 3D (pyvista where VTK can
render off screen, else matplotlib).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SkinError
from ..hierarchy import forward_kinematics
from ..transforms import quat_from_axis_angle, trs_to_matrix

__all__ = [
    "candy_tube",
    "outward_faces",
    "mesh_volume",
    "joint_skin",
    "CandyMeasure",
    "candy_measure",
    "ring_twist_angles",
    "plot_candy_sweep",
    "plot_bend_profile",
    "plot_twist_flip",
    "plot_candy_meshes",
    "show_candy",
    "plot_complex_rotation",
    "finite_difference_errors",
    "plot_dual_derivative",
]

_AXES = {"twist": np.array([1.0, 0.0, 0.0]), "bend": np.array([0.0, 0.0, 1.0])}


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
        Blend width σ of the weights in metres (default 0.3 of a bone's length, the tube's default).
    radius, length : float
        Metres.

    Returns
    -------
    SkinnedAsset
        Nodes ``bone_0`` (at x = 0), ``bone_1`` (at x = length/2) and the mesh node.
    """
    from ..data import tube  # layer 7

    return tube(bones=2, length=length, radius=radius, rings_per_bone=rings_per_bone, segments=segments, falloff=falloff)


def outward_faces(positions, faces) -> np.ndarray:
    r"""Faces of a closed mesh that is convex at rest, each reordered to wind counter-clockwise seen from outside.

    A face is outward when its normal :math:`n_f` points away from the centroid :math:`c` of the
    vertices, :math:`n_f\cdot(\bar p_f - c) > 0`; that holds for every face of a convex closed mesh,
    such as the rest cylinder, whatever order its faces were written in. The volume formula needs it.

    Parameters
    ----------
    positions : (v, 3) float
        Rest positions (convex).
    faces : (f, 3) int

    Returns
    -------
    faces : (f, 3) int
    """
    P = np.asarray(positions, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).copy()
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    n = np.cross(b - a, c - a)
    flip = np.einsum("ij,ij->i", n, (a + b + c) / 3.0 - P.mean(axis=0)) < 0
    F[flip] = F[flip][:, ::-1]
    return F


def mesh_volume(positions, faces) -> float:
    r"""Volume enclosed by a closed, consistently (outward) oriented triangle mesh.

    By the divergence theorem, a sum of signed tetrahedra from the origin:

    .. math:: V = \frac16\sum_{f} a_f\cdot(b_f\times c_f)

    Parameters
    ----------
    positions : (v, 3) float
    faces : (f, 3) int

    Returns
    -------
    float
        Cubic metres; negative if the faces wind inward.
    """
    P = np.asarray(positions, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def joint_skin(asset, angle: float, motion: str = "twist") -> np.ndarray:
    r"""Skinning matrices :math:`S = K B` with the child bone rotated by ``angle`` about its joint.

    ``motion="twist"`` turns ``bone_1`` about the bone axis x, ``"bend"`` about z. The pose is the base
    pose with bone 1's local matrix times :math:`R(\text{angle})`; forward kinematics gives K.

    Parameters
    ----------
    asset : SkinnedAsset
        From :func:`candy_tube`.
    angle : float
        Radians.
    motion : {"twist", "bend"}

    Returns
    -------
    S : (2, 4, 4) float
    """
    if motion not in _AXES:
        raise SkinError(f"motion={motion!r}: choose 'twist' (about the bone axis x) or 'bend' (about z)")
    local = asset.base_pose.matrices().copy()
    local[1] = local[1] @ trs_to_matrix(rotation=quat_from_axis_angle(_AXES[motion], float(angle)))
    K = forward_kinematics(asset.hierarchy, local)
    return asset.skinning_matrices_from(K)[0]


@dataclass
class CandyMeasure:
    """The candy-wrapper numbers at each angle (all relative to the rest mesh).

    Attributes
    ----------
    degrees : (n,) float
    lbs_radius, dqs_radius : (n,) float
        Middle ring: twist, mean distance to the bone axis / r; bend, least distance to the joint / r.
    lbs_volume, dqs_volume : (n,) float
        Mesh volume / rest volume.
    lbs_min, lbs_max, dqs_min, dqs_max : (n,) float
        Least and greatest distance to the posed skeleton (the two bone segments) / r of the side
        vertices (for a bend: of the outer half, away from the bend): below 1 the surface caves in,
        above 1 it bulges.
    """

    motion: str
    degrees: np.ndarray
    lbs_radius: np.ndarray
    dqs_radius: np.ndarray
    lbs_volume: np.ndarray
    dqs_volume: np.ndarray
    lbs_min: np.ndarray
    lbs_max: np.ndarray
    dqs_min: np.ndarray
    dqs_max: np.ndarray


def _segment_distance(P, a, b):
    d = b - a
    s = np.clip((P - a) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(P - (a + s[:, None] * d), axis=1)


def _tube_parts(asset):
    prim = asset.primitives[0]
    P0 = np.asarray(prim.positions, dtype=np.float64)
    F = outward_faces(P0, prim.faces)
    joint = asset.base_pose.translation[1].astype(float)
    length = 2.0 * float(joint[0])
    rr = np.hypot(P0[:, 1], P0[:, 2])
    radius = float(rr.max())
    side = rr > 0.99 * radius
    middle = side & (np.abs(P0[:, 0] - joint[0]) < 1e-9)
    return prim, P0, F, joint, length, radius, side, middle


def candy_measure(asset=None, degrees=np.linspace(0.0, 180.0, 37), motion: str = "twist") -> CandyMeasure:
    r"""Skin the candy cylinder with LBS and DQS at each angle and measure radius, volume and skeleton distance.

    Parameters
    ----------
    asset : SkinnedAsset, optional
        Default :func:`candy_tube()`.
    degrees : (n,) float
        Angles of the child bone, in degrees.
    motion : {"twist", "bend"}

    Returns
    -------
    CandyMeasure
    """
    from ..skinning import dqs, lbs  # layer 6

    asset = candy_tube() if asset is None else asset
    prim, P0, F, joint, length, radius, side, middle = _tube_parts(asset)
    V0 = mesh_volume(P0, F)
    probe = side & (P0[:, 1] < 0) if motion == "bend" else side  # a bend towards +y: the outer half
    deg = np.atleast_1d(np.asarray(degrees, dtype=np.float64))
    rows = []
    for d in deg:
        th = math.radians(d)
        S = joint_skin(asset, th, motion)
        end = joint + (length / 2) * (np.array([1.0, 0, 0]) if motion == "twist" else np.array([math.cos(th), math.sin(th), 0.0]))
        row = []
        for X in (lbs(P0, prim.joints, prim.weights, S), dqs(P0, prim.joints, prim.weights, S)):
            if motion == "twist":
                r = np.hypot(X[middle, 1], X[middle, 2]).mean() / radius
            else:
                r = np.linalg.norm(X[middle] - joint, axis=1).min() / radius
            dist = np.minimum(_segment_distance(X[probe], np.zeros(3), joint), _segment_distance(X[probe], joint, end)) / radius
            row.append((r, mesh_volume(X, F) / V0, dist.min(), dist.max()))
        rows.append(row)
    a = np.array(rows)  # (n, 2 methods, 4)
    return CandyMeasure(motion, deg, a[:, 0, 0], a[:, 1, 0], a[:, 0, 1], a[:, 1, 1], a[:, 0, 2], a[:, 0, 3], a[:, 1, 2], a[:, 1, 3])


def ring_twist_angles(asset=None, degrees=np.linspace(0.0, 360.0, 49)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""How far the middle ring turned about the bone axis under LBS and DQS, as the child twists 0..360 degrees.

    Under DQS the middle ring turns by half of the child's twist *the short way*: up to 180 degrees
    that is :math:`\theta/2`; just past it the child's rotation is nearer to :math:`\theta - 360^\circ`
    and the ring jumps to :math:`\theta/2 - 180^\circ`: the mesh flips. LBS's ring turns by
    :math:`\theta/2` continuously but shrinks to nothing at 180 degrees on the way.

    Returns
    -------
    degrees, lbs_angle, dqs_angle : (n,) float
        Degrees; the ring's angle is that of its vertex at rest on +y, in (-180, 180].
    """
    from ..skinning import dqs, lbs

    asset = candy_tube() if asset is None else asset
    prim, P0, F, joint, length, radius, side, middle = _tube_parts(asset)
    i = int(np.flatnonzero(middle)[np.argmax(P0[middle, 1])])  # the middle-ring vertex on +y
    deg = np.asarray(degrees, dtype=np.float64)
    out = []
    for d in deg:
        S = joint_skin(asset, math.radians(d), "twist")
        angles = []
        for X in (lbs(P0[i : i + 1], prim.joints[i : i + 1], prim.weights[i : i + 1], S), dqs(P0[i : i + 1], prim.joints[i : i + 1], prim.weights[i : i + 1], S)):
            y, z = X[0, 1], X[0, 2]
            angles.append(math.degrees(math.atan2(z, y)) if math.hypot(y, z) > 1e-9 else float("nan"))
        out.append(angles)
    a = np.array(out)
    return deg, a[:, 0], a[:, 1]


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
    """
    plt = _plt()
    m = candy_measure() if measure is None else measure
    if fig is None:
        fig = plt.figure(figsize=(9, 3.4))
    else:
        fig.clear()
    ax1, ax2 = fig.subplots(1, 2)
    word = "twist" if m.motion == "twist" else "bend"
    ax1.plot(m.degrees, m.lbs_radius, "C3-", label="LBS")
    ax1.plot(m.degrees, m.dqs_radius, "C0-", label="DQS")
    if m.motion == "twist":
        ax1.plot(m.degrees, np.abs(np.cos(np.radians(m.degrees) / 2)), "k:", label=r"$|\cos(\theta/2)|$")
    ax1.set_xlabel(f"{word} of the child bone (degrees)")
    ax1.set_ylabel("middle ring radius / rest radius")
    ax1.set_ylim(-0.05, 1.2)
    ax1.legend(loc="lower left")
    ax2.plot(m.degrees, m.lbs_volume, "C3-", label="LBS")
    ax2.plot(m.degrees, m.dqs_volume, "C0-", label="DQS")
    ax2.set_xlabel(f"{word} of the child bone (degrees)")
    ax2.set_ylabel("volume / rest volume")
    ax2.set_ylim(min(0.0, float(np.nanmin(m.lbs_volume))) - 0.05, 1.2)
    ax2.legend(loc="lower left")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        if mark is not None:
            ax.axvline(mark, color="0.5", lw=1)
    fig.suptitle(f"Candy wrapper: {word}ing the child bone, LBS against DQS")
    fig.tight_layout()
    return fig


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


def _skinned(asset, degrees: float, motion: str):
    from ..skinning import dqs, lbs

    prim = asset.primitives[0]
    S = joint_skin(asset, math.radians(degrees), motion)
    return lbs(prim.positions, prim.joints, prim.weights, S), dqs(prim.positions, prim.joints, prim.weights, S), prim.faces


def plot_candy_meshes(degrees: float = 180.0, motion: str = "twist", asset=None, fig=None):
    """The skinned cylinder with LBS and DQS side by side, drawn with matplotlib (3D axes).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    asset = candy_tube(rings_per_bone=8, segments=24) if asset is None else asset
    L, D, F = _skinned(asset, degrees, motion)
    fig = plt.figure(figsize=(9, 3.6)) if fig is None else fig
    fig.clear()
    J = np.asarray(asset.primitives[0].joints)
    child = np.where(J == 1, np.asarray(asset.primitives[0].weights), 0.0).sum(axis=1)
    face_c = child[F].mean(axis=1)
    for k, (X, name) in enumerate(((L, "LBS"), (D, "DQS"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        tri = ax.plot_trisurf(X[:, 0], X[:, 2], X[:, 1], triangles=F, cmap="coolwarm", linewidth=0.1, edgecolor="0.3", antialiased=True)
        tri.set_array(face_c)
        tri.set_clim(0, 1)
        ax.set_title(f"{name}, {motion} {degrees:.0f}°")
        both = np.vstack([L, D])[:, [0, 2, 1]]
        lo, hi = both.min(axis=0) - 0.05, both.max(axis=0) + 0.05
        for setlim, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, hi):
            setlim(a, b)
        ax.set_box_aspect(tuple(hi - lo), zoom=1.3)
        ax.view_init(elev=20, azim=-70)
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def show_candy(degrees: float = 180.0, motion: str = "twist", asset=None, window_size=(900, 360), show: bool = True):
    """The skinned cylinder, LBS (left) and DQS (right), in 3D: pyvista where VTK renders, else matplotlib.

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
    L, D, F = _skinned(asset, degrees, motion)
    prim = asset.primitives[0]
    child = np.where(np.asarray(prim.joints) == 1, np.asarray(prim.weights), 0.0).sum(axis=1)
    faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
    pl = pv.Plotter(shape=(1, 2), window_size=list(window_size), off_screen=True)
    for k, (X, name) in enumerate(((L, "LBS"), (D, "DQS"))):
        pl.subplot(0, k)
        mesh = pv.PolyData(X, faces)
        mesh["child weight"] = child
        pl.add_mesh(mesh, scalars="child weight", cmap="coolwarm", clim=(0, 1), show_edges=True, edge_color="gray", show_scalar_bar=False)
        pl.add_text(f"{name}, {motion} {degrees:.0f} deg", font_size=10)
        pl.camera_position = [(2.0, 3.5, 7.5), (2.0, 0.4, 0.0), (0, 1, 0)]
    pl.link_views()
    if not show:
        return pl
    return pl.show(jupyter_backend=render.jupyter_backend())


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


def finite_difference_errors(f, x: float, steps=None):
    r"""Errors of forward and central differences against the dual-number derivative, for several steps h.

    Returns
    -------
    steps, forward_error, central_error, exact : arrays and float
        ``exact`` is :math:`f'(x)` from :func:`coursekit.numbers.derivative`.
    """
    from ..numbers import derivative

    h = np.logspace(-15, -1, 29) if steps is None else np.asarray(steps, dtype=float)
    _, exact = derivative(f, float(x))
    fx = float(f(float(x)))
    fwd = np.array([abs((float(f(x + s)) - fx) / s - exact) for s in h])
    cen = np.array([abs((float(f(x + s)) - float(f(x - s))) / (2 * s) - exact) for s in h])
    return h, fwd, cen, exact


def plot_dual_derivative(f, x: float, label: str = "f", fig=None):
    """How far finite differences are from the exact (dual number) derivative, against the step h.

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
    ax.axhline(np.finfo(float).eps * max(abs(exact), 1.0), color="C0", lw=1.2, label="dual number: exact to rounding")
    ax.set_xlabel("step h")
    ax.set_ylabel(f"|error| of {label}'(x) at x = {x:g}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

