"""Interactive app of chapter 03: the current pose is combine(base pose, delta), in either meaning.

The arm's base pose is bent (so that its joints' base rotations are not the identity). Sliders set a
delta: a rotation of each joint (degrees about z) and a translation of the elbow (in metres). A toggle
picks the meaning of *combine*:

- **concatenate**: the delta acts in the joint's own base-pose frame, :math:`T_b R_b S_b\\,T_d R_d S_d`;
- **add**: each channel on its own, :math:`t = t_b + t_d`, the translation in the parent's frame.

The figure shows the base pose (grey, dashed), the current pose in the chosen mode (blue) and, faint,
the other mode (orange): rotations agree, translations part. With every slider at 0 the delta is the
identity and both give the base pose.
"""

from __future__ import annotations

import numpy as np

from ...hierarchy import Pose, combine
from ...transforms import quat_from_axis_angle
from ..figure import Figure
from ..skeleton import CURRENT_COLOR, OTHER_COLOR, draw_skeleton, joint_positions, setup_view
from .base import App
from .live import LiveFigure

__all__ = ["CombineApp", "combine_app", "combine_figure"]

BENT_ARM_DEGREES = (20.0, 50.0, -30.0)
#: The largest delta translation of the moved joint along x and along y (metres), the sliders' range.
MOVE_METRES = 0.6


def _bent_arm():
    from ... import data

    return data.arm(3, base_angles=np.radians(BENT_ARM_DEGREES))


def combine_figure(skeleton, delta: Pose, mode: str = "concatenate", extent=None):
    """The base pose, combine(base, delta, mode) and, faint, the other mode, in the front view.

    Parameters
    ----------
    skeleton : coursekit.data.Skeleton
    delta : Pose
    mode : {"concatenate", "add"}
    extent : (k, 3) float, optional
        Points the view must also show (the app passes its sliders' whole reach, so that the limits stay put).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _combine_canvas(skeleton)
    _draw_combine(fig.axes[0], skeleton, delta, mode, extent)
    return fig


def _combine_canvas(skeleton) -> Figure:
    """The figure, its axes and the base pose, which no slider moves (the app keeps them and redraws over them)."""
    fig = Figure(figsize=(5.6, 4.6), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    draw_skeleton(ax, skeleton.hierarchy, skeleton.base_pose, "front", color="0.6", linestyle="--", linewidth=1.5,
                  label="base pose", zorder=1, markersize=4)
    return fig


def _draw_combine(ax, skeleton, delta: Pose, mode: str, extent) -> None:
    """Draw combine(base, delta) in both modes over :func:`_combine_canvas`'s base pose, and the view around them."""
    h, base = skeleton.hierarchy, skeleton.base_pose
    other = "add" if mode == "concatenate" else "concatenate"
    now, alt = combine(base, delta, mode), combine(base, delta, other)
    draw_skeleton(ax, h, alt, "front", color=OTHER_COLOR, linewidth=5, alpha=0.35, label=f"{other} (other mode)")
    draw_skeleton(ax, h, now, "front", color=CURRENT_COLOR, label=f"{mode}", names=True, zorder=3, frames=True,
                  frame_scale=0.15)
    pts = np.concatenate([joint_positions(h, p) for p in (base, now, alt)] +
                         ([np.asarray(extent)] if extent is not None else []))
    setup_view(ax, "front", pts)
    # in the frame, not the canvas: a pose can reach under it, and the legend must stay on top
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(f"current pose = combine(base, delta, '{mode}')", fontsize=10)


class CombineApp(App):
    """Delta sliders and a combine-mode toggle over a bent arm.

    Parameters
    ----------
    skeleton : coursekit.data.Skeleton, optional
        Default the built-in 3-link arm with its base pose bent by ``BENT_ARM_DEGREES``.
    dpi : int
        Resolution of the figure.
    background : bool, optional
        See :class:`~coursekit.viz.widgets.base.App` (default: draw on a worker thread in a live kernel).

    Attributes
    ----------
    sliders : dict of str to ipywidgets slider
        ``"<joint> rot"`` in degrees, and ``"elbow dx"``, ``"elbow dy"`` in metres.
    mode : ipywidgets.ToggleButtons
        ``"concatenate"`` or ``"add"``.
    image : ipywidgets.Image
        Shows the figure, a PNG redrawn on every change.
    png : bytes
        The PNG last drawn.
    live : coursekit.viz.widgets.live.LiveFigure
        The figure, kept for the app's life: each state is drawn over its cached background (the base pose).
    widget : ipywidgets.VBox
    """

    #: PNG frames even in a live lab: joint names and frame axes on every frame; step p95 195 ms drawn in the
    #: page, 170 ms as PNGs
    #: (``benchmarks/widgets.py``, both ways in one run on a 2-core machine).
    page_figures = False

    def __init__(self, skeleton=None, dpi: int = 72, background: bool | None = None):
        import ipywidgets as W

        super().__init__(background)
        self.skeleton = _bent_arm() if skeleton is None else skeleton
        self.dpi = dpi
        h = self.skeleton.hierarchy
        self.rot_joints = tuple(n for n in h.names if h.children(n))
        self.move_joint = self.rot_joints[1] if len(self.rot_joints) > 1 else self.rot_joints[0]
        # from a root at the origin, every joint of either mode stays within the links' length plus the
        # longest delta translation: the view's limits hold for every slider setting (no frame redraws the axes)
        reach = sum(self.skeleton.lengths) + float(np.hypot(MOVE_METRES, MOVE_METRES))
        self._extent = np.array([[-reach, -reach, 0.0], [reach, reach, 0.0]])
        style = {"description_width": "140px"}  # "shoulder rot (deg)" in full
        self.sliders = {
            f"{j} rot": W.IntSlider(value=0, min=-180, max=180, step=5, description=f"{j} rot (deg)", style=style,
                                    layout=W.Layout(width="390px"))
            for j in self.rot_joints
        }
        for axis in ("dx", "dy"):
            self.sliders[f"{self.move_joint} {axis}"] = W.FloatSlider(
                value=0.0, min=-MOVE_METRES, max=MOVE_METRES, step=0.05, description=f"{self.move_joint} {axis} (m)",
                style=style, layout=W.Layout(width="390px"), readout_format=".2f")
        self.mode = W.ToggleButtons(options=["concatenate", "add"], value="concatenate", description="combine:")
        self.readout = W.HTML()
        self.image = self.figure_widget()
        self.png = b""
        self.live = LiveFigure(_combine_canvas(self.skeleton), dpi=self.dpi * self.scale)
        for s in (*self.sliders.values(), self.mode):
            self.on(s)
        self.widget = W.VBox([self.mode, *self.sliders.values(), self.readout, self.image])
        self.start()

    def delta(self) -> Pose:
        """The delta pose the sliders describe."""
        h = self.skeleton.hierarchy
        d = Pose.identity(len(h))
        for j in self.rot_joints:
            d.rotation[h.index(j)] = quat_from_axis_angle([0.0, 0.0, 1.0], np.radians(self.sliders[f"{j} rot"].value))
        k = h.index(self.move_joint)
        d.translation[k, 0] = self.sliders[f"{self.move_joint} dx"].value
        d.translation[k, 1] = self.sliders[f"{self.move_joint} dy"].value
        return d

    def draw(self) -> None:
        d = self.delta()
        mode, ax = self.mode.value, self.live.fig.axes[0]
        self.show_live(self.image, self.live, lambda: _draw_combine(ax, self.skeleton, d, mode, self._extent))
        self.png = self.image.value
        base = self.skeleton.base_pose
        cat, add = combine(base, d, "concatenate"), combine(base, d, "add")
        k = self.skeleton.hierarchy.index(self.move_joint)
        gap = float(np.linalg.norm(cat.translation[k] - add.translation[k]))
        same_as_base = combine(base, d, self.mode.value).allclose(base)
        self.readout.value = (
            f"<code>{self.move_joint}</code> local translation: concatenate "
            f"<code>{np.round(cat.translation[k, :2], 3).tolist()}</code>, add "
            f"<code>{np.round(add.translation[k, :2], 3).tolist()}</code> (apart by {gap:.3f} m)"
            + ("; the delta is the identity, so the current pose is the base pose" if same_as_base else "")
        )


def combine_app(skeleton=None, background: bool | None = None) -> CombineApp:
    """Chapter 03's app: delta sliders, a concatenate/add toggle, and the base and current pose (see :class:`CombineApp`)."""
    return CombineApp(skeleton, background=background)
