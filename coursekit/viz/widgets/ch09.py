"""Interactive app of chapter 09: the candy wrapper, LBS and DQS side by side.

Twist the child bone of the two-bone cylinder about its axis (0 to 360 degrees) or bend it (0 to
120 degrees) and watch linear blend skinning (left) collapse while dual quaternion skinning (right)
keeps the tube round. Below, the middle ring's radius and the mesh's volume against the angle, with
the slider's angle marked. Past 180 degrees of twist, see DQS flip the short way round.

The 3D views are one pyvista scene built once (points updated in place, rendered off screen into an
``ipywidgets.Image``); where VTK cannot render here they are drawn with matplotlib. In a live JupyterLab
(:func:`~coursekit.viz.widgets.base.page_rendering`) the browser draws them instead: two
:class:`~coursekit.viz.widgets.meshview.SkinnedMeshView` panels hold the tube on the page's GPU and a
frame sends the two skinning matrices; each panel skins with chapter 10's shader (LBS, DQS). The plot is one
:class:`~coursekit.viz.widgets.live.LiveFigure` per motion: its curves are drawn once, a frame adds
the angle's line.

Why a frame is fast: software OpenGL (llvmpipe) spends two thirds of a render on 4x multisampling
(about 60 ms against 20 ms for this scene). In a live kernel a frame that follows a slider or the
Play is rendered without it, and once nothing has moved for :attr:`CandyApp.settle` seconds the view
is rendered once more, antialiased, as a still (what an interactive viewer's level of detail does).
Without a kernel (tests, scripts, nbval) every frame is the antialiased still.
"""

from __future__ import annotations

import numpy as np

from .. import dq as D
from ..figure import Figure, image_png
from .base import App, Player, Settle, page_rendering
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
        self._readouts: dict[tuple, object] = {}
        self.antialiased = True
        self._still = True  # the first frame is the cell's output: the still
        self._settle = Settle(self._ask_still, self.settle)
        lo, hi, step = self.RANGES[motion]
        self.motion = W.ToggleButtons(options=["twist", "bend"], value=motion, description="motion")
        self.angle = W.FloatSlider(value=float(np.clip(degrees, lo, hi)), min=lo, max=hi, step=step, description="degrees",
                                   continuous_update=True, layout=W.Layout(width="520px"))
        self.player = Player(self, self._advance, self.interval)
        self.play = self.player.play
        # two lines kept for it (an HTML widget's line is 28 px, --jp-widgets-inline-height): the second
        # (past 180°) comes and goes without moving the plot below
        self.readout = W.HTML(layout=W.Layout(min_height="56px"))
        self.view = self.image_widget()
        self.plot = self.figure_widget()
        pv = None if backend == "matplotlib" else render.pyvista()
        if pv is None and backend == "pyvista":
            raise RuntimeError("CandyApp: pyvista cannot render here; use backend='matplotlib'")
        self.backend = "pyvista" if pv is not None else "matplotlib"
        if pv is None:
            if backend == "auto":  # asked for matplotlib: nothing to explain
                render.notice()
        else:
            self._build_pyvista(pv)
        self.views: tuple = ()
        if self.backend == "pyvista" and page_rendering():
            self.views = self._page_views()
            self.view = W.HBox(list(self.views))
        self.player.drive(*self.views, self.plot)
        self.on(self.motion, self._on_motion)
        self.on(self.angle, self._on_angle)
        self.widget = W.VBox([W.HBox([self.motion, self.play]), self.angle, self.readout, self.view, self.plot])
        self.start()

    # --- 3D ---------------------------------------------------------------------------------------
    def _build_pyvista(self, pv):
        F = np.asarray(self._prim.faces)
        faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
        self._pl = pv.Plotter(shape=(1, 2), window_size=list(self.size), off_screen=True)
        self._samples = self._pl.render_window.GetMultiSamples()  # the still's antialiasing
        self._meshes = []
        self._labels = []
        for k, name in enumerate(("LBS", "DQS")):
            self._pl.subplot(0, k)
            mesh = pv.PolyData(np.asarray(self._prim.positions, dtype=float).copy(), faces)
            # the lesson's stripes: straight along the tube at rest, so a twist winds them into a spiral
            # (a colour by weight runs along the tube and shows no twist at all)
            mesh.cell_data["colour"] = (255 * self._stripe_colours()).round().astype(np.uint8)
            self._pl.add_mesh(mesh, scalars="colour", rgb=True, preference="cell", show_edges=True,
                              edge_color="gray", line_width=0.5)
            self._labels.append(self._pl.add_text(name, font_size=10))
            self._pl.camera_position = [(2.0, 3.0, 7.0), (2.0, 0.6, 0.0), (0, 1, 0)]
            self._meshes.append(mesh)
        self._pl.link_views()

    def _stripe_colours(self) -> np.ndarray:
        """``(f, 3)`` RGB in [0, 1]: each face's stripe (:func:`coursekit.viz.dq.candy_stripes`), as in the lesson's views."""
        F = np.asarray(self._prim.faces)
        return D.STRIPE_COLOURS[D.candy_stripes(np.asarray(self._prim.positions), F)]

    def _page_views(self) -> tuple:
        """The LBS and DQS panels drawn in the page: the tube sent once, coloured and framed as the still."""
        from . import meshview as mv

        buffers = mv.mesh_buffers(self.asset, "lbs")
        half = (self.size[0] // 2, self.size[1])  # pyvista's shape=(1, 2) splits the window in two
        bounds = np.array([[-0.5, -2.5, -2.5], [4.5, 2.5, 2.5]])  # the tube (length 4, radius 0.5) in any pose
        views = []
        for k, name in enumerate(("LBS", "DQS")):
            view = mv.SkinnedMeshView(size=half, view_scale=2.0, label=name, edges=True, show_skeleton=False,
                                      method=name.lower())
            view.set_mesh(buffers, len(self.asset.skins[0].joints))
            view.set_colors(self._stripe_colours(), per="face")
            self._pl.subplot(0, k)
            view.set_camera(self._pl.camera, bounds)
            view.background = mv.hex_colors([self._pl.renderer.GetBackground()])[0]
            view.on_fallback(lambda _reason: self._page_failed())
            views.append(view)
        return tuple(views)

    def _page_failed(self) -> None:
        # a page without WebGL2: both panels show PNG frames (halves of the pyvista view) from now on
        for view in self.views:
            if not view.png_frames:
                view.png_frames = True
        self._shown.pop("view", None)
        self.redraw()

    def _send_page(self, motion: str, degrees: float) -> None:
        """Both panels' frame: the tube's two skinning matrices at ``degrees`` (each panel converts for its method),
        and while playing those of the next ticks' angles (the page shows them as the ticks come)."""
        import math

        from ...skinning.measure import joint_skin

        with self.lock:
            tick = self.player.value
            if self._shown.get("page") == (motion, degrees, tick):
                return
            S = joint_skin(self.asset, math.radians(degrees), motion)
            coming = self.player.upcoming(degrees, self._next_angle(motion))
            ahead = [([joint_skin(self.asset, math.radians(d), motion)], None) for d in coming]
            for view, method in zip(self.views, ("lbs", "dqs")):
                view.set_frame([S], method, tick=tick, ahead=ahead)
            self._shown["page"] = (motion, degrees, tick)

    def _next_angle(self, motion: str):
        """``step(degrees, dt)`` for :meth:`Player.upcoming`: the angle one Play tick on, as :meth:`_advance`
        moves the slider (None at the range's end, where the Play stops)."""
        _, hi, step = self.RANGES[motion]
        swept = self.player.sweep_next(hi, step)

        def next_angle(d, dt):
            d = swept(d, dt)
            return None if d is None else _degrees(d)

        return next_angle

    def _draw_page(self, motion: str, degrees: float, still: bool) -> None:
        """Send the frame's two skinning matrices to both panels; the pyvista still once nothing moves."""
        self._send_page(motion, degrees)
        if still:
            self._draw_panels(motion, degrees)
        else:
            self._settle.poke()

    def _draw_panels(self, motion: str, degrees: float, still: bool = True) -> None:
        """The pyvista view, cut in its two panels, as each page view's PNG (its still, or its frames)."""
        from .. import render

        if self._shown.get("panels") in ((motion, degrees, True), (motion, degrees, still)):
            return
        L, Dq, _ = D.candy_skinned(self.asset, degrees, motion)
        with render.RENDER_LOCK:
            for mesh, X in zip(self._meshes, (L, Dq)):
                mesh.points[:] = X
                mesh.Modified()
            img = render.gl_call(_render, self._pl, self._samples if still else 0)
        half = img.shape[1] // 2
        for view, part in zip(self.views, (img[:, :half], img[:, half:])):
            self.show_png(view, image_png(np.ascontiguousarray(part)), scale=1.0)
        self._shown["panels"] = (motion, degrees, still)
        self.antialiased = still or self._samples == 0

    def _draw(self, motion: str, degrees: float, still: bool) -> None:
        if self.views and not any(v.png_frames for v in self.views):
            self._draw_page(motion, degrees, still)
            return
        if self.views:  # the page could not draw: its panels show the kernel's frames
            self._draw_panels(motion, degrees, still)
            if not still:
                self._settle.poke()
            return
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
        self._page_frame()

    def _on_angle(self, change):
        # the browser's slider sends back a value it has snapped to its step, e.g. 182.00000000000003
        # for 182: the same angle, no frame
        if _degrees(change["new"]) == _degrees(change["old"]):
            return False
        self._page_frame()
        return None

    def _advance(self, _seconds: float, ticks: int):
        # one step of the motion's range per tick (the slider's min and max are that range)
        self.player.sweep(self.angle, ticks, self.RANGES[self.motion.value][2])
        self._page_frame()

    def _page_frame(self) -> None:
        """With the page drawing, send the 3D frame from the event's handler at once: its few hundred bytes
        need not wait for the readout and the plot, which the draw makes in the kernel."""
        if self.views and not any(v.png_frames for v in self.views):
            self._send_page(self.motion.value, _degrees(self.angle.value))

    def _measure(self, motion: str, degrees: float):
        """The readout's measures at one angle (cached: the slider has a few hundred angles, a measure takes ~50 ms)."""
        key = (motion, degrees)
        if key not in self._readouts:
            self._readouts[key] = D.candy_measure(self.asset, [degrees], motion)
        return self._readouts[key]

    def draw(self) -> None:
        motion, deg = self.motion.value, _degrees(self.angle.value)
        still, self._still = self._still or not self.redraws.background, False
        self._draw(motion, deg, still)  # first: the 3D view is what follows the hand
        self._draw_plot(motion, deg)
        if not self.player.due():
            return  # while playing, the readout a few times a second (the views and the plot every tick)
        m = self._measure(motion, deg)
        word = "middle ring radius" if motion == "twist" else "joint ring, least distance to the joint"
        flip = ""
        if motion == "twist" and deg > 180:
            flip = (f"<br>Past 180°: the child's rotation is nearer {deg - 360:.0f}° than {deg:.0f}°; DQS blends the "
                    f"short way (middle ring {(deg - 360) / 2:.0f}°, not {deg / 2:.0f}°).")
        self.readout.value = (
            f"<b>{motion} {deg:.0f}°</b>: {word} / r: LBS <b>{m.lbs_radius[0]:.3f}</b>, DQS <b>{m.dqs_radius[0]:.3f}</b>; "
            f"volume / rest: LBS <b>{m.lbs_volume[0]:.3f}</b>, DQS <b>{m.dqs_volume[0]:.3f}</b>{flip}"
        )

    def _draw_plot(self, motion: str, deg: float) -> None:
        """The sweep plot's mark at ``deg`` (and while playing, the next ticks' marks, for the page)."""
        if self._shown.get("plot") != (motion, deg):
            live = self._sweep(motion)
            axes, gaps = live.fig.axes, self._gaps[motion]
            with self.lock:
                tick = self.player.value
                coming = self.player.upcoming(deg, self._next_angle(motion))

            def mark(d):
                return (motion, d), lambda: D.draw_candy_mark(axes, d, gaps=gaps)

            key, draw = mark(deg)
            self.show_live(self.plot, live, draw, key=key, tick=tick, ahead=[mark(d) for d in coming])
            self._shown["plot"] = (motion, deg)


def candy_wrapper_app(motion: str = "twist", degrees: float = 150.0, backend: str = "auto",
                      background: bool | None = None) -> CandyApp:
    """The chapter 09 app: ``ck.viz.widgets.ch09.candy_wrapper_app()`` in a notebook cell."""
    return CandyApp(motion, degrees, backend, background=background)

