"""Interactive app of chapter 09: the candy wrapper, LBS and DQS side by side.

Twist the child bone of the two-bone cylinder about its axis (0 to 360 degrees) or bend it (0 to
120 degrees) and watch linear blend skinning (left) collapse while dual quaternion skinning (right)
keeps the tube round. Below, the middle ring's radius and the mesh's volume against the angle, with
the slider's angle marked. Past 180 degrees of twist, see DQS flip the short way round.

The 3D views are one pyvista scene built once (points updated in place, rendered off screen into an
``ipywidgets.Image``); where VTK cannot render here they are drawn with matplotlib. The plot is one
:class:`~coursekit.viz.widgets.live.LiveFigure` per motion: its curves are drawn once, a frame adds
the angle's line.

Why a frame is fast: software OpenGL (llvmpipe) spends two thirds of a render on 4x multisampling
(about 60 ms against 20 ms for this scene). In a live kernel a frame that follows a slider or the
Play is rendered without it, and once nothing has moved for :attr:`CandyApp.settle` seconds the view
is rendered once more, antialiased, as a still (what an interactive viewer's level of detail does).
Without a kernel (tests, scripts, nbval) every frame is the antialiased still.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from .. import dq as D
from ..figure import Figure, image_png
from .base import App, Player
from .live import LiveFigure

__all__ = ["CandyApp", "candy_wrapper_app"]


def _degrees(value) -> float:
    """The slider's angle with the last bits of a float step's rounding dropped (nanodegrees)."""
    return round(float(value), 9)


def _render(plotter, samples: int):
    """Render ``plotter`` with ``samples`` multisamples per pixel; the frame ``(h, w, 3)`` uint8 (on the GL thread)."""
    window = plotter.render_window
    if window.GetMultiSamples() != samples:
        window.SetMultiSamples(samples)  # VTK makes the framebuffer anew on the next render
    plotter.render()
    return plotter.screenshot(return_img=True)


class _Settle:
    """Call ``still()`` once, ``delay`` seconds after the last :meth:`poke` (a thread only while waiting).

    Each poke moves the deadline on, so a slider dragged or a Play running never gets a still in
    between its frames; the still comes when they stop.
    """

    def __init__(self, still, delay: float):
        self._still = still
        self.delay = float(delay)
        self._cv = threading.Condition()
        self._due: float | None = None
        self._thread: threading.Thread | None = None

    def poke(self) -> None:
        with self._cv:
            self._due = time.monotonic() + self.delay
            if self._thread is None:
                self._thread = threading.Thread(target=self._wait, name="coursekit-still", daemon=True)
                self._thread.start()
            self._cv.notify_all()

    def _wait(self) -> None:
        while True:
            with self._cv:
                while (left := self._due - time.monotonic()) > 0:
                    self._cv.wait(left)
                self._due = None
            self._still()
            with self._cv:
                if self._due is None:  # no poke while still() ran: done (a later poke starts a new thread)
                    self._thread = None
                    return


class CandyApp(App):
    """Twist/bend toggle, angle slider and Play driving the LBS and DQS views and the measurement plot.

    Parameters
    ----------
    motion : {"twist", "bend"}
    degrees : float
    backend : {"auto", "pyvista", "matplotlib"}
    size : (int, int)
        Pixels of the 3D view (both panels).

    Attributes
    ----------
    widget : ipywidgets.VBox
    backend : str
        ``"pyvista"`` or ``"matplotlib"``, what the 3D view uses.
    player : Player
        Each tick (every :attr:`interval` ms) turns the child bone by one slider step, 2 degrees: 40
        degrees a second; playing stops at the end of the range.
    antialiased : bool
        Whether the 3D view shown now is the antialiased still (always, without a live kernel).
    sweeps : dict of str to LiveFigure
        The plot of each motion shown so far.
    """

    #: (min, max, step) of the slider in degrees. The Play moves by whole steps: the browser's slider
    #: snaps its value to the step's grid and sends it back, and would fight a Play between them.
    RANGES = {"twist": (0.0, 360.0, 2.0), "bend": (0.0, 120.0, 2.0)}
    #: Milliseconds between Play ticks: 20 frames a second where a frame draws in time, one step a
    #: tick, 40 degrees a second (it was 5 degrees every 120 ms, 41.7 a second).
    interval = 50
    #: Seconds without a new frame before the 3D view is rendered again antialiased (live kernel only).
    settle = 0.3

    def __init__(self, motion: str = "twist", degrees: float = 150.0, backend: str = "auto", size=(820, 300),
                 background: bool | None = None):
        import ipywidgets as W

        from .. import render

        super().__init__(background)
        self.asset = D.candy_tube(rings_per_bone=8, segments=24)
        prim = self.asset.primitives[0]
        self._prim = prim
        self.size = size
        self._measures = {
            "twist": D.candy_measure(self.asset, np.arange(0.0, 361.0, 10.0), "twist"),
            "bend": D.candy_measure(self.asset, np.arange(0.0, 121.0, 10.0), "bend"),
        }
        self.sweeps: dict[str, LiveFigure] = {}
        self._meshes_live: LiveFigure | None = None  # the matplotlib 3D view, where VTK cannot render
        self._gaps: dict[str, list] = {}
        self._shown: dict[str, tuple] = {}  # what each image shows now: redrawing the same is skipped
        self.antialiased = True
        self._still = True  # the first frame is the cell's output: the still
        self._settle = _Settle(self._ask_still, self.settle)
        lo, hi, step = self.RANGES[motion]
        self.motion = W.ToggleButtons(options=["twist", "bend"], value=motion, description="motion")
        self.angle = W.FloatSlider(value=float(np.clip(degrees, lo, hi)), min=lo, max=hi, step=step, description="degrees",
                                   continuous_update=True, layout=W.Layout(width="520px"))
        self.player = Player(self, self._advance, self.interval)
        self.play = self.player.play
        self.readout = W.HTML()
        self.view = self.image_widget()
        self.plot = self.image_widget()
        pv = None if backend == "matplotlib" else render.pyvista()
        if pv is None and backend == "pyvista":
            raise RuntimeError("CandyApp: pyvista cannot render here; use backend='matplotlib'")
        self.backend = "pyvista" if pv is not None else "matplotlib"
        if pv is None:
            if backend == "auto":  # asked for matplotlib: nothing to explain
                render.notice()
        else:
            self._build_pyvista(pv)
        self.on(self.motion, self._on_motion)
        self.on(self.angle, self._on_angle)
        self.widget = W.VBox([W.HBox([self.motion, self.play]), self.angle, self.readout, self.view, self.plot])
        self.start()

    # --- 3D ---------------------------------------------------------------------------------------
    def _build_pyvista(self, pv):
        F = np.asarray(self._prim.faces)
        faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
        child = np.where(np.asarray(self._prim.joints) == 1, np.asarray(self._prim.weights), 0.0).sum(axis=1)
        self._pl = pv.Plotter(shape=(1, 2), window_size=list(self.size), off_screen=True)
        self._samples = self._pl.render_window.GetMultiSamples()  # the still's antialiasing
        self._meshes = []
        self._labels = []
        for k, name in enumerate(("LBS", "DQS")):
            self._pl.subplot(0, k)
            mesh = pv.PolyData(np.asarray(self._prim.positions, dtype=float).copy(), faces)
            mesh["child weight"] = child
            self._pl.add_mesh(mesh, scalars="child weight", cmap="coolwarm", clim=(0, 1), show_edges=True,
                              edge_color="gray", show_scalar_bar=False)
            self._labels.append(self._pl.add_text(name, font_size=10))
            self._pl.camera_position = [(2.0, 3.0, 7.0), (2.0, 0.6, 0.0), (0, 1, 0)]
            self._meshes.append(mesh)
        self._pl.link_views()

    def _draw(self, motion: str, degrees: float, still: bool) -> None:
        if self.backend == "pyvista":
            from .. import render

            if self._shown.get("view") in ((motion, degrees, True), (motion, degrees, still)):
                return  # drawn already, as well or better
            L, Dq, _ = D.candy_skinned(self.asset, degrees, motion)
            with render.RENDER_LOCK:
                for mesh, X in zip(self._meshes, (L, Dq)):
                    mesh.points[:] = X
                    mesh.Modified()  # VTK re-reads the points only when told they changed
                img = render.gl_call(_render, self._pl, self._samples if still else 0)
            self.antialiased = still or self._samples == 0
            self._shown["view"] = (motion, degrees, still)
            self.show_png(self.view, image_png(img), scale=1.0)  # software GL: 1x keeps a frame fast
            if not still:
                self._settle.poke()
            return
        if self._shown.get("view") == (motion, degrees):
            return
        if self._meshes_live is None:
            fig = Figure(figsize=(self.size[0] / 80, self.size[1] / 80))
            D.candy_meshes_axes(fig)
            self._meshes_live = LiveFigure(fig, dpi=80 * self.scale)
        axes = self._meshes_live.fig.axes
        # the limits and titles follow the angle: each frame redraws the (axis-less) panels in full
        self.show_png(self.view, self._meshes_live.frame(lambda: D.draw_candy_meshes(axes, degrees, motion, self.asset)))
        self._shown["view"] = (motion, degrees)

    def _ask_still(self) -> None:
        if self.play.playing:  # frames slower than `settle` (a busy machine): no still between a Play's frames
            self._settle.poke()
            return
        self._still = True
        self.redraw()

    # --- the plot ---------------------------------------------------------------------------------
    def _sweep(self, motion: str) -> LiveFigure:
        """The plot of ``motion``'s sweep, made the first time it is shown, and the boxes its mark leaves out.

        The mark is drawn over the cached plot, so it would cross the legends and the spines that
        the figure drawn in one go draws over it; it leaves out their boxes instead.
        """
        live = self.sweeps.get(motion)
        if live is None:
            # 2.6 in at 80 dpi: the view, the sweep and the controls fit a 1280 x 800 window together
            fig = D.plot_candy_sweep(self._measures[motion], fig=Figure(figsize=(self.size[0] / 80, 2.6)))
            live = self.sweeps[motion] = LiveFigure(fig, dpi=80 * self.scale)
            live.frame()  # the background, laid out: the legends' boxes are final now
            renderer = live.canvas.get_renderer()
            pad = live.dpi / 72  # 1 pt, the mark's width, in pixels
            gaps = []
            for ax in fig.axes:
                to_axes = ax.transAxes.inverted()
                box = ax.get_legend().get_window_extent(renderer).padded(pad)
                x0, x1 = ax.transData.inverted().transform([(box.x0, 0.0), (box.x1, 0.0)])[:, 0]
                (_, y0), (_, y1) = to_axes.transform([(0.0, box.y0), (0.0, box.y1)])
                # the spines along the top and bottom: the mark (its cap reaches half its width on) stops at them
                spine = max(ax.spines[side].get_linewidth() for side in ("top", "bottom"))
                edge = float((spine + 1.0) / 2 * live.dpi / 72 / ax.bbox.height)
                gaps.append([(float(x0), float(x1), float(y0), float(y1)), (-np.inf, np.inf, -np.inf, edge),
                             (-np.inf, np.inf, 1.0 - edge, np.inf)])
            self._gaps[motion] = gaps
        return live

    # --- events -----------------------------------------------------------------------------------
    def _on_motion(self, change):
        lo, hi, step = self.RANGES[change["new"]]
        value = min(self.angle.value, hi)
        with self.quiet(self.angle):
            self.angle.max, self.angle.min, self.angle.step = hi, lo, step
            self.angle.value = value

    @staticmethod
    def _on_angle(change):
        # the browser's slider sends back a value it has snapped to its step, e.g. 182.00000000000003
        # for 182: the same angle, no frame
        if _degrees(change["new"]) == _degrees(change["old"]):
            return False
        return None

    def _advance(self, _seconds: float, ticks: int):
        # one step of the motion's range per tick (the slider's min and max are that range)
        self.player.sweep(self.angle, ticks, self.RANGES[self.motion.value][2])

    def draw(self) -> None:
        motion, deg = self.motion.value, _degrees(self.angle.value)
        still, self._still = self._still or not self.redraws.background, False
        m = D.candy_measure(self.asset, [deg], motion)
        word = "middle ring radius" if motion == "twist" else "joint ring, least distance to the joint"
        flip = ""
        if motion == "twist" and deg > 180:
            flip = (f"<br>Past 180°: the child's rotation is nearer to {deg - 360:.0f}° than to {deg:.0f}°, so DQS "
                    f"blends the short way and the middle ring turns by {(deg - 360) / 2:.0f}°, not {deg / 2:.0f}°.")
        self.readout.value = (
            f"<b>{motion} {deg:.0f}°</b>: {word} / r: LBS <b>{m.lbs_radius[0]:.3f}</b>, DQS <b>{m.dqs_radius[0]:.3f}</b>; "
            f"volume / rest: LBS <b>{m.lbs_volume[0]:.3f}</b>, DQS <b>{m.dqs_volume[0]:.3f}</b>{flip}"
        )
        self._draw(motion, deg, still)
        if self._shown.get("plot") != (motion, deg):
            live = self._sweep(motion)
            axes, gaps = live.fig.axes, self._gaps[motion]
            self.show_png(self.plot, live.frame(lambda: D.draw_candy_mark(axes, deg, gaps=gaps)))
            self._shown["plot"] = (motion, deg)


def candy_wrapper_app(motion: str = "twist", degrees: float = 150.0, backend: str = "auto",
                      background: bool | None = None) -> CandyApp:
    """The chapter 09 app: ``ck.viz.widgets.ch09.candy_wrapper_app()`` in a notebook cell."""
    return CandyApp(motion, degrees, backend, background=background)

