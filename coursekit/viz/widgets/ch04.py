"""Interactive app of chapter 04: bend a few joints and watch K, B and S = K B.

Each slider sets one joint's delta rotation (degrees, about the joint's local z). On every change the
app runs the slides' update loop on a :class:`coursekit.HierarchyState` (base + delta, convert, FK,
S = K B) and redraws one figure: the skeleton's base pose (grey, dashed) under its current pose, the
distance of every skinning matrix from the identity, and the skinning matrix of one chosen joint. At
the base pose (every slider at 0) all of S is the identity.

The figure is a PNG in an ``ipywidgets.Image`` (see :mod:`coursekit.viz.widgets.base`), so the app
works without an interactive matplotlib backend, and a test can compare the image bytes before and
after moving a slider.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...hierarchy import HierarchyState, Pose
from ...skinning.measure import identity_deviation
from ...transforms import quat_from_axis_angle
from ..figure import Figure
from ..skeleton import (
    CURRENT_COLOR,
    VIEWS,
    draw_matrix,
    draw_skeleton,
    joint_positions,
    plot_identity_deviation,
    setup_view,
)
from .base import App
from .live import LiveFigure

__all__ = ["BindPoseApp", "bind_pose_app", "bind_pose_figure"]

_DEFAULT_JOINTS = {
    "humanoid": ("l_shoulder", "l_elbow", "r_shoulder", "r_elbow", "l_hip"),
}


def bind_pose_figure(state: HierarchyState, show: str | int | None = None, view: str = "front", extent=None):
    """The app's figure for a solved state: base and current pose, ||S_n - I|| per joint, one S_n.

    Parameters
    ----------
    state : HierarchyState
        After :meth:`HierarchyState.update`.
    show : str or int, optional
        The joint whose skinning matrix is printed, default the one farthest from the identity.
    view : str
        Skeleton view, see :mod:`coursekit.viz.skeleton`.
    extent : (m, 3) float, optional
        Points the skeleton view must contain (keeps the axes still while sliders move).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _bind_pose_canvas()
    _draw_base_pose(fig.axes, state, view)
    _draw_bind_pose(fig.axes, state, show, view, extent)
    return fig


def _bind_pose_canvas() -> Figure:
    """The figure and its three empty panels (the app keeps them and redraws into them)."""
    fig = Figure(figsize=(11.0, 3.9), layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=[1.2, 1.3, 1.0])
    for i in range(3):
        fig.add_subplot(grid[0, i])
    return fig


def _draw_base_pose(axes, state: HierarchyState, view: str) -> None:
    """What does not move with the sliders: the base pose, the legend, the first panel's title."""
    from matplotlib.lines import Line2D

    ax = axes[0]
    draw_skeleton(ax, state.hierarchy, state.pose_set.base_pose, view, color="0.6", linestyle="--", linewidth=1.5,
                  zorder=1, markersize=4)
    # handles of their own: the app draws the current pose anew every frame, over a legend drawn once
    ax.legend(handles=[Line2D([], [], color="0.6", linestyle="--", linewidth=1.5, label="base pose"),
                       Line2D([], [], color=CURRENT_COLOR, linewidth=2.5, label="current pose")],
              loc="lower right", fontsize=7)
    ax.set_title("base pose and current pose", fontsize=10)


def _draw_bind_pose(axes, state: HierarchyState, show, view: str, extent, ymax: float | None = None) -> None:
    """What the sliders move: the current pose, ||S_n - I|| per joint, one S_n (bars up to ``ymax``, default fitted)."""
    ax, bars, matrix = axes
    h = state.hierarchy
    base = state.pose_set.base_pose
    S = state.skinning_matrices
    dev = identity_deviation(S)
    # a joint and its unmoved children have the same S up to rounding: the first of them, not whichever
    # rounding favours this frame (a title that flips between them would redraw the whole figure)
    k = int(np.argmax(np.round(dev, 9))) if show is None else h.index(show)
    draw_skeleton(ax, h, state.world_transforms, view)
    p = joint_positions(h, state.world_transforms)
    ax.plot(*p[k, list(VIEWS[view][:2])], marker="o", markersize=11, markerfacecolor="none",
            markeredgecolor="tab:red", linestyle="none")
    pts = np.concatenate([p, joint_positions(h, base)] + ([np.asarray(extent)] if extent is not None else []))
    setup_view(ax, view, pts)
    plot_identity_deviation(S, h.names, ax=bars, ymax=max(4.0, 1.1 * float(dev.max())) if ymax is None else ymax)
    draw_matrix(matrix, S[k], f"S of {h.names[k]}")


class BindPoseApp(App):
    """Sliders for a few joints' delta rotations driving a HierarchyState and its figure.

    Parameters
    ----------
    skeleton : coursekit.data.Skeleton, optional
        Default the built-in humanoid.
    joints : sequence of str, optional
        Joints that get a slider (default: both shoulders and elbows and the left hip).
    view : str
        ``"front"`` or ``"side"``.
    dpi : int
        CSS pixels per inch of the figure (its PNG has ``dpi * scale``). 90 shows the 11 in figure 990 px
        wide, so that its 7-8 pt tick labels and matrix entries are 9-10 px, and it still fits a notebook
        in a 1280 px window.
    background : bool, optional
        Draw on a worker thread (default: inside a live kernel); see :class:`~coursekit.viz.widgets.base.App`.

    Attributes
    ----------
    state : HierarchyState
    sliders : dict of joint name to ipywidgets.IntSlider
        Delta rotation about the joint's local z, in degrees.
    image : ipywidgets.Image
        Shows the figure, a PNG redrawn on every change.
    png : bytes
        The PNG last drawn.
    widget : ipywidgets.VBox
        What the notebook displays.
    """

    #: PNG frames even in a live lab: a 4x4 matrix of numbers, an image and 17 bars per frame; step p95 356 ms
    #: drawn in the page, 284 ms as PNGs
    #: (``benchmarks/widgets.py``, both ways in one run on a 2-core machine).
    page_figures = False

    def __init__(self, skeleton=None, joints: Sequence[str] | None = None, view: str = "front", dpi: int = 90,
                 background: bool | None = None):
        import ipywidgets as W

        from ... import data

        super().__init__(background)

        self.skeleton = data.humanoid() if skeleton is None else skeleton
        h = self.skeleton.hierarchy
        if joints is None:
            joints = _DEFAULT_JOINTS.get(self.skeleton.name, tuple(n for n in h.names if h.children(n))[:4])
        self.joints = tuple(h.names[h.index(j)] for j in joints)
        self.view = view
        self.dpi = dpi
        self.state = HierarchyState(h, self.skeleton.pose_set())
        # the reach of the skeleton, so the view does not jump while sliders move
        r = float(np.max(np.linalg.norm(joint_positions(h, self.skeleton.base_pose) -
                                        joint_positions(h, self.skeleton.base_pose)[0], axis=1)))
        c = joint_positions(h, self.skeleton.base_pose)[0]
        self._extent = np.array([c - r, c + r])
        style = {"description_width": "120px"}  # "r_shoulder (deg)" whole
        self.sliders = {
            j: W.IntSlider(value=0, min=-180, max=180, step=5, description=f"{j} (deg)", style=style,
                           continuous_update=True, layout=W.Layout(width="380px"))
            for j in self.joints
        }
        self.show = W.Dropdown(options=["farthest from I", *h.names], value="farthest from I", description="show S of",
                               style=style, layout=W.Layout(width="300px"))
        self.reset = W.Button(description="base pose (all 0)", layout=W.Layout(width="160px"))
        self.readout = W.HTML()
        self.image = self.figure_widget()
        self.png = b""
        self._ymax = 4.0
        canvas = _bind_pose_canvas()
        _draw_base_pose(canvas.axes, self.state, view)
        self.live = LiveFigure(canvas, dpi=self.dpi * self.scale)
        for s in (*self.sliders.values(), self.show):
            self.on(s)
        self.reset.on_click(self._on_reset)
        controls = W.VBox([*self.sliders.values(), W.HBox([self.show, self.reset])])
        self.widget = W.VBox([controls, self.readout, self.image])
        self.start()

    def delta(self) -> Pose:
        """The delta pose the sliders describe."""
        d = Pose.identity(len(self.skeleton))
        h = self.skeleton.hierarchy
        for j, s in self.sliders.items():
            d.rotation[h.index(j)] = quat_from_axis_angle([0.0, 0.0, 1.0], np.radians(s.value))
        return d

    def draw(self) -> None:
        """Run the update loop for the sliders' delta and draw the figure."""
        self.state.update(self.delta())
        show = None if self.show.value == "farthest from I" else self.show.value
        axes = self.live.fig.axes
        # the bars' scale only grows, in whole units: a frame that keeps the limits is drawn over the
        # cached background, one that changes them redraws the whole figure
        dev = identity_deviation(self.state.skinning_matrices)
        self._ymax = max(self._ymax, float(np.ceil(1.1 * dev.max())))
        self.show_live(self.image, self.live,
                       lambda: _draw_bind_pose(axes, self.state, show, self.view, self._extent, self._ymax))
        self.png = self.image.value
        moved = [n for n, d in zip(self.skeleton.names, dev) if d > 1e-9]
        self.readout.value = (
            f"<code>max ||S - I|| = {dev.max():.3f}</code>; joints whose S is not the identity: "
            f"{', '.join(moved) if moved else 'none (base pose: every S = I)'}"
        )

    def _on_reset(self, _button) -> None:
        with self.quiet(*self.sliders.values()):
            for s in self.sliders.values():
                s.value = 0
        self.redraw()


def bind_pose_app(skeleton=None, joints: Sequence[str] | None = None, view: str = "front",
                  background: bool | None = None) -> BindPoseApp:
    """Chapter 04's app: sliders for a few joints' delta rotations, the base and current pose, and S (see
    :class:`BindPoseApp`)."""
    return BindPoseApp(skeleton, joints, view, background=background)
