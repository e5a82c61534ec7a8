"""Interactive apps of chapter 07: a 2D arm to solve, a word to write, a 3D leg that bends a mesh.

- :func:`ik_app`: set a target with sliders, pick a solver; the chain after each iteration (faded),
  every solver's error per iteration on a log scale, and the joint limits (orange wedges).
- :func:`path_app`: the end effector writes a word; Play steps along the path, solved point by
  point with warm starts (pick the solver to re-trace).
- :func:`tube_app`: the 3D two-bone solution poses chapter 06's skinned tube
  (:func:`coursekit.ik.skinned.two_bone_skinned`) and linear blend skinning deforms it.

Every app is an :class:`~coursekit.viz.widgets.base.App`: one coalesced redraw of PNG bytes into an
``ipywidgets.Image``; :func:`path_app` plays with a :class:`~coursekit.viz.widgets.base.Player`. The
``*_figure`` functions return the Figure an app shows for one state; the two planar apps keep that
figure and redraw only what a state changes over its background
(:class:`~coursekit.viz.widgets.live.LiveFigure`), the leg keeps one off-screen pyvista plotter.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .. import ik as vik
from ..figure import Figure, image_png, title_text
from .base import App, Player, Settle, page_rendering
from .live import LiveFigure

__all__ = ["BackgroundCache", "IKApp", "PathApp", "TubeApp", "ik_app", "path_app", "tube_app", "ik_figure", "path_figure", "tube_figure"]


# --------------------------------------------------------------------------------------------------
# a planar arm and its solvers
# --------------------------------------------------------------------------------------------------


class BackgroundCache(LiveFigure):
    """A :class:`LiveFigure` for this chapter's figures: more backgrounds kept, and a cheaper signature.

    :func:`ik_figure`'s iteration axis takes one of a few lengths (:data:`IK_ITERATION_AXES`); a
    target moved back and forth changes it often, and each length keeps its background
    (:func:`path_figure`: one per solver).
    """

    #: Backgrounds kept (each is the figure's RGBA pixels: 4.6 MB for ik_figure at 2x).
    capacity = 8

    def _signatures(self) -> tuple:
        # LiveFigure's signature asks every axis for its ticks and tick labels (about 6 ms for two
        # panels); here the ticks follow from the limits, the scale, the axes' place and the locator
        # and formatter (no frame of this chapter sets tick labels), so those stand in for them
        sig = []
        for ax in self.fig.axes:
            sig += [ax.get_position().bounds, ax.get_xlim(), ax.get_ylim(), ax.get_visible(), ax.title.get_text(),
                    ax._left_title.get_text(), ax._right_title.get_text()]
            for axis in (ax.xaxis, ax.yaxis):
                sig += [axis.get_scale(), axis.get_label_text(), id(axis.get_major_locator()),
                        id(axis.get_major_formatter())]
        return tuple(sig)


def ik_figure(chain, target, results: dict, method: str) -> Figure:
    """The chain after each iteration of ``results[method]`` (left) and every solver's error curve (right).

    Parameters
    ----------
    chain : PlanarChain
    target : (2,) float
    results : dict of str to IKResult
        Solved with ``record=True``, one per solver name.
    method : str
        Whose iterations to draw.
    """
    fig = _ik_canvas(chain)
    _draw_ik(fig.axes, chain, target, results, method)
    return fig


#: Errors below this are drawn at it in :func:`ik_figure` (a converged solve stops near 1e-7 to
#: 1e-12; what is smaller is rounding).
IK_ERROR_FLOOR = 1e-13

#: Error axis of :func:`ik_figure`: every error a solver can have here fits (the largest, a target
#: 1.1 reaches from an arm pointing the other way, is 2.1 reaches, 5 length units), so the axis
#: stays put while the target moves.
IK_ERROR_LIMITS = (0.3 * IK_ERROR_FLOOR, 30.0)

#: Iteration axis lengths of :func:`ik_figure`: the shortest that holds the longest run is used,
#: so the axis changes (and the app redraws its background) only when a run crosses one of them.
IK_ITERATION_AXES = tuple(int(m * 10**e) for e in range(1, 5) for m in (1, 1.5, 2, 3, 5, 7))


def _iteration_axis(n: int) -> tuple[float, float]:
    """x limits for runs of up to ``n`` iterations: the next of :data:`IK_ITERATION_AXES`, with a margin.

    The axis is linear to 10 and logarithmic after (:func:`coursekit.viz.ik._error_axes`): the margins are
    half an iteration on the left and a quarter of the top on the right, so that the last tick's label
    never hangs over the axes' edge (the frozen layout would not make room for it).
    """
    k = int(np.searchsorted(IK_ITERATION_AXES, n))
    top = IK_ITERATION_AXES[k] if k < len(IK_ITERATION_AXES) else n
    return -0.5, 1.25 * top


def _ik_canvas(chain) -> Figure:
    """The two panels with what does not depend on the solution: the reach, the error axis, the legends
    (the app keeps them)."""
    from ...ik import METHODS

    fig = Figure(figsize=(10, 4.5), layout="tight")
    left, right = fig.subplots(1, 2)
    vik._iteration_axes(left, chain)
    vik._error_axes(right)
    right.set_ylim(*IK_ERROR_LIMITS)
    # lower right: converged runs end above it (near the tolerance), stalled ones run along the top
    vik._error_legend(right, METHODS, loc="lower right")
    return fig


def _draw_ik(axes, chain, target, results: dict, method: str) -> None:
    left, right = axes
    r = results[method]
    vik._draw_iterations(left, chain, r, target, color=vik.COLORS[method])
    title_text(left, vik._iteration_title(r))
    right.set_xlim(*_iteration_axis(max(len(x.errors) - 1 for x in results.values())))
    vik._draw_error_curves(right, results, floor=IK_ERROR_FLOOR, highlight=method)


class IKApp(App):
    """A planar arm: the target from two sliders, a solver, joint limits on or off.

    Every change solves the target with every solver (``record=True``), so the error curves compare
    them; the status line reports the picked one.

    Attributes
    ----------
    chain : PlanarChain
        With the joint limits; ``free`` is the same arm without them.
    tx, ty : ipywidgets.FloatSlider
    method : ipywidgets.Dropdown
    use_limits : ipywidgets.Checkbox
    status : ipywidgets.HTML
    image : ipywidgets.Image
    results : dict of str to IKResult
        The last draw's solutions.
    live : BackgroundCache
        :func:`ik_figure`'s figure, redrawn frame by frame (one for :attr:`chain`, one for :attr:`free`:
        this is the one drawn last).
    widget : ipywidgets.VBox
    """

    #: Figure dots per inch (times :attr:`scale` in the PNG).
    dpi = 80

    def __init__(self, lengths=(1.0, 0.8, 0.6), limits=((-1.2, 2.5), (0.0, 2.4), (-1.5, 1.5)),
                 background: bool | None = None):
        import ipywidgets as W

        from ...ik import METHODS, PlanarChain

        super().__init__(background)
        self.chain = PlanarChain(lengths, limits=limits)
        self.free = PlanarChain(lengths)
        R = self.chain.reach
        self.tx = W.FloatSlider(value=0.6 * R, min=-1.1 * R, max=1.1 * R, step=0.02, description="target x")
        self.ty = W.FloatSlider(value=0.4 * R, min=-1.1 * R, max=1.1 * R, step=0.02, description="target y")
        self.method = W.Dropdown(options=list(METHODS), value="dls", description="solver")
        self.use_limits = W.Checkbox(value=True, description="joint limits")
        self.status = W.HTML()
        self.readout = self.status  # where a failed background draw is reported
        self.image = self.figure_widget()
        self.results: dict = {}
        self._lives: dict = {}
        self.live = self._live(self.chain)
        for w in (self.tx, self.ty, self.method, self.use_limits):
            self.on(w)
        self.widget = W.VBox([W.HBox([self.tx, self.ty]), W.HBox([self.method, self.use_limits]), self.status, self.image])
        self.start()

    def draw(self) -> None:
        from ...ik import METHODS, solve

        with self.lock:
            chain = self.chain if self.use_limits.value else self.free
            target = [self.tx.value, self.ty.value]
            method = self.method.value
        results = {m: solve(chain, target, method=m, record=True) for m in METHODS}
        r = results[method]
        self.results = results
        runs = ", ".join(f"{m} {x.iterations}" for m, x in results.items())
        why = "" if r.reason == "converged" else f"<br>{r.reason}"  # the reason adds nothing to converged=True
        self.status.value = (f"<b>{method}</b>: converged={r.converged}, {r.iterations} iterations, "
                             f"error {r.error:.2e}{why}<br>iterations: {runs}")
        live = self.live = self._live(chain)
        self.show_live(self.image, live, lambda: _draw_ik(live.fig.axes, chain, target, results, method))

    def _live(self, chain) -> BackgroundCache:
        # one figure per arm: the arm with limits has the "joint limits" legend entry, the free one not
        if id(chain) not in self._lives:
            self._lives[id(chain)] = BackgroundCache(_ik_canvas(chain), dpi=self.dpi * self.scale)
        return self._lives[id(chain)]


def ik_app(lengths=(1.0, 0.8, 0.6), limits=((-1.2, 2.5), (0.0, 2.4), (-1.5, 1.5)), background: bool | None = None) -> IKApp:
    """Chapter 07's planar arm app (see :class:`IKApp`)."""
    return IKApp(lengths, limits, background=background)


# --------------------------------------------------------------------------------------------------
# writing a word
# --------------------------------------------------------------------------------------------------


def path_figure(chain, path, trace, frame: int, pen_down=None) -> Figure:
    """The word's path, the part traced up to point ``frame`` (0-based) and the arm there; ``pen_down``
    (:func:`coursekit.ik.word_pen_down`) draws the moves between strokes faintly."""
    fig = _path_canvas(path, pen_down)
    _draw_path(fig.axes[0], chain, path, trace, frame, pen_down)
    return fig


def _path_canvas(path, pen_down) -> Figure:
    """The panel with the word in it (the app keeps it and draws the arm into it)."""
    fig = Figure(figsize=(7, 4.5))
    vik._path_axes(fig.subplots(), path, pen_down)
    return fig


def _draw_path(ax, chain, path, trace, frame: int, pen_down, limits=None) -> None:
    vik._draw_path_trace(ax, chain, path, trace, frame, pen_down=pen_down, limits=limits)
    title_text(ax, vik._path_title(trace, frame, len(path)))


class PathApp(App):
    """The end effector writes ``word``; the arm is solved with warm starts for every point first.

    The point slider (1-based, like the figure's title) is the playhead. Its :class:`Player` moves
    it on by :attr:`points_per_tick` points every 50 ms tick (20 frames a second) and stops at the
    end of the word (Play again writes it from the start). Ticks that arrive while a frame is being
    drawn collapse into one draw of the latest point (frames are skipped, never queued), as for
    every app on the base. A frame draws only the arm and its track over the word, which is drawn
    once (:class:`~coursekit.viz.widgets.live.LiveFigure`).

    Attributes
    ----------
    chain : PlanarChain
    path : (points, 2) float
    trace : PathTrace
        The solved path for the current solver.
    player : Player
        Its ``play`` is the ``ipywidgets.Play``.
    play : ipywidgets.Play
    frame : ipywidgets.IntSlider
        The point drawn, 1 to ``points``.
    solver : ipywidgets.Dropdown
    info : ipywidgets.HTML
    image : ipywidgets.Image
    live : BackgroundCache
        :func:`path_figure`'s figure, redrawn frame by frame (its background once per solver: a
        trace's poses set the view).
    widget : ipywidgets.VBox
    """

    #: Figure dots per inch (times :attr:`scale` in the PNG).
    dpi = 80

    #: Points of the path per Play tick: 160 points a second, the 1210 points of "hello" in 7.6 s.
    points_per_tick = 8

    #: Frames of the first Play ticks go to the page once the figure rests (App.prefetch_play).
    prefetch_play = True

    def __init__(self, word: str = "hello", lengths=(1.0, 0.8, 0.6), points: int = 1210, method: str = "dls",
                 background: bool | None = None):
        import ipywidgets as W

        from ...ik import METHODS, PlanarChain, word_path, word_pen_down

        super().__init__(background)
        self.chain = PlanarChain(lengths)
        self.path = word_path(word, points=points, origin=(-1.1, 0.9), size=0.5)
        self.pen_down = word_pen_down(word, points=points, origin=(-1.1, 0.9), size=0.5)
        self.points = len(self.path)
        self.frame = W.IntSlider(value=1, min=1, max=self.points, description="point")
        self.player = Player(self, self._advance, interval=50)
        self.play = self.player.play
        self.solver = W.Dropdown(options=list(METHODS), value=method, description="solver")
        self.info = W.HTML()
        self.readout = self.info
        self.image = self.figure_widget()
        self.player.drive(self.image)
        self.trace = None
        self.live = BackgroundCache(_path_canvas(self.path, self.pen_down), dpi=self.dpi * self.scale)
        self._retrace(None)
        self.on(self.frame)
        self.on(self.solver, self._retrace)
        self.widget = W.VBox([W.HBox([self.play, self.frame, self.solver]), self.info, self.image])
        self.start()

    def _advance(self, _seconds: float, ticks: int) -> None:
        self.player.sweep(self.frame, ticks, self.points_per_tick)

    def _retrace(self, _change) -> None:
        from ...ik import trace_path

        tr = trace_path(self.chain, self.path, method=self.solver.value)
        self.trace = tr
        self._limits = vik._path_limits(self.chain, self.path, tr)  # the view frames every pose of the trace
        self.info.value = (f"{self.solver.value}: all {self.points} points within 1e-6: {tr.all_converged}, worst error "
                           f"{tr.worst_error:.1e}, largest joint jump {tr.max_jump:.3f} rad, {1e3 * tr.seconds:.0f} ms")

    def draw(self) -> None:
        with self.lock:
            trace, k, limits, solver = self.trace, self.frame.value - 1, self._limits, self.solver.value
            tick = self.player.value
            # as sweep() moves the slider (k is its value - 1)
            coming = self.player.upcoming(k, self.player.sweep_next(self.frame.max - 1, self.points_per_tick))
        ax = self.live.fig.axes[0]

        def frame(k):
            return (solver, k), lambda: _draw_path(ax, self.chain, self.path, trace, k, self.pen_down, limits)

        key, draw = frame(k)
        self.show_live(self.image, self.live, draw, key=key, tick=tick, ahead=[frame(n) for n in coming])


def path_app(word: str = "hello", lengths=(1.0, 0.8, 0.6), points: int = 1210, method: str = "dls",
             background: bool | None = None) -> PathApp:
    """Chapter 07's writing arm (see :class:`PathApp`)."""
    return PathApp(word, lengths, points, method, background=background)


# --------------------------------------------------------------------------------------------------
# a skinned leg
# --------------------------------------------------------------------------------------------------


def tube_figure(vertices, faces, result, target) -> Figure:
    """Matplotlib 3D view of a skinned leg: the deformed mesh, the bones and the target."""
    fig = Figure(figsize=(6, 5))
    vik.draw_skinned_tube(fig.add_subplot(projection="3d"), vertices, faces, result, target)
    return fig


_POLES = {"pole +y (elbow up)": (0.0, 1.0, 0.0), "pole -y (knee down)": (0.0, -1.0, 0.0),
          "pole +z (toward you)": (0.0, 0.0, 1.0)}


class TubeApp(App):
    """A 3D two-bone leg on chapter 06's skinned tube: move the target and pick the pole.

    In a live JupyterLab the page draws it (:class:`~coursekit.viz.widgets.meshview.SkinnedMeshView`,
    WebGL2 at 2x): the mesh goes once, a change sends S = K B of its two joints, the chain and the
    target, and pyvista's PNG is the view's still, made once the sliders rest. Elsewhere it is drawn
    with pyvista off screen where VTK renders here (one plotter for the app's life, one PNG per
    change, at 1x: software GL), else with matplotlib 3D after a one-line notice. ``vtk=False``
    forces matplotlib.

    Attributes
    ----------
    asset : SkinnedAsset
        ``ck.data.tube(bones=2)``.
    sliders : dict of str to ipywidgets.FloatSlider
        ``"x"``, ``"y"``, ``"z"``: the target.
    pole : ipywidgets.Dropdown
    info : ipywidgets.HTML
    image : ipywidgets.Image or SkinnedMeshView
    view : SkinnedMeshView or None
        The page-drawn view (the same as ``image``), where the page draws.
    limb : SkinnedLimb
        The last draw's pose: K, skinned vertices, IK result.
    backend : str
        ``"pyvista"`` or ``"matplotlib"``.
    widget : ipywidgets.VBox
    """

    size = (640, 480)

    def __init__(self, vtk: bool | None = None, background: bool | None = None):
        import ipywidgets as W

        from ... import data
        from .. import render

        super().__init__(background)
        self.sliders = {k: W.FloatSlider(value=v, min=-4.5, max=4.5, step=0.1, description=k, continuous_update=False)
                        for k, v in (("x", 2.0), ("y", 2.5), ("z", 0.5))}
        self.pole = W.Dropdown(options=_POLES, value=(0.0, 1.0, 0.0), description="pole")
        self.info = W.HTML()
        self.readout = self.info
        self.image = self.image_widget()
        self.asset = data.tube(bones=2)
        self.faces = np.asarray(self.asset.primitives[0].faces)
        self.limb = self._solve(*self._state())
        self._pv = render.pyvista() if vtk is not False else None
        self.backend = "matplotlib" if self._pv is None else "pyvista"
        if self._pv is None and vtk is not False:
            render.notice()
        if self._pv is not None:
            self._build_scene()
        self.view = self._page_view() if self._pv is not None and page_rendering() else None
        if self.view is not None:
            self.image = self.view
        for w in (*self.sliders.values(), self.pole):
            self.on(w)
        self.widget = W.VBox([W.HBox(list(self.sliders.values())), self.pole, self.info, self.image])
        self.start()

    #: The page view's camera: pyvista's of :meth:`_plotter` (VTK's 30 degree view angle).
    CAMERA = SimpleNamespace(position=(0.5, 0.5, 24.0), focal_point=(0.5, 0.5, 0.0), up=(0.0, 1.0, 0.0),
                             view_angle=30.0)

    def _page_view(self):
        """The leg drawn by the page at 2x (:class:`~coursekit.viz.widgets.meshview.SkinnedMeshView`): the
        mesh sent once, then a frame is S = K B of its joints, the joints and the target; the pyvista
        PNG is its still, made once the sliders rest."""
        from . import meshview as mv

        view = mv.SkinnedMeshView(size=self.size, view_scale=self.scale)
        why = mv.page_unsupported(self.asset)
        if why is not None:
            view.fall_back(why)
            return view
        # the bones as the still draws them: hip -> knee -> foot, the IK chain's points (the foot is no joint of the skin)
        view.set_mesh(mv.mesh_buffers(self.asset, "lbs"), len(self.asset.skins[0].joints), [[0, 1], [1, 2]])
        view.set_colors(np.tile(self._pv.Color("lightsteelblue").float_rgb, (self.asset.vertex_count, 1)))
        # the box every pose and target stays in: the sliders' range, and the leg around its hip
        view.set_camera(self.CAMERA, np.array([[-4.5, -4.5, -4.5], [4.5, 4.5, 4.5]]))
        view.background = mv.hex_colors([self._pv.Color(self._pv.global_theme.background).float_rgb])[0]
        view.xray = True  # pyvista's mesh is 85 % opaque: the bones inside show through
        view.on_fallback(lambda _reason: self.redraw())  # no WebGL2 in the page: PNG frames from now on
        self._settle = Settle(self._ask_still, self.still_delay)
        self._still = True
        return view

    def _ask_still(self) -> None:
        self._still = True
        self.redraw()

    def _state(self):
        with self.lock:
            return [s.value for s in self.sliders.values()], self.pole.value

    def _solve(self, target, pole):
        from ...ik.skinned import two_bone_skinned

        return two_bone_skinned(self.asset, target, pole)

    def _build_scene(self) -> None:
        pv = self._pv
        V, r = self.limb.vertices, self.limb.result
        cells = np.hstack([np.full((len(self.faces), 1), 3), self.faces]).ravel()
        self._mesh = pv.PolyData(V.copy(), cells)
        self._bones = pv.lines_from_points(r.positions.copy())
        self._ball = pv.Sphere(radius=0.15)
        self._ball_rest = self._ball.points.copy()
        self._pl = None  # made by the first draw, on the OpenGL thread

    def _plotter(self):
        # One off-screen plotter for the app's life, made and rendered on coursekit's OpenGL thread:
        # a frame moves the meshes' points and renders again (40 ms here against 190 ms for a new
        # plotter per frame). Off screen only: no render window or trame server is shown, so no
        # live view can show black or garbled frames in a browser.
        pl = self._pv.Plotter(window_size=self.size, off_screen=True)
        pl.add_mesh(self._mesh, color="lightsteelblue", smooth_shading=True, opacity=0.85)  # normals follow the points
        pl.add_mesh(self._bones, color="black", line_width=5)
        pl.add_mesh(self._ball, color="crimson")
        pl.add_axes()
        # far enough that a target anywhere in the sliders' box (up to 4.5 toward the camera) stays in view
        pl.camera_position = [(0.5, 0.5, 24.0), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0)]
        return pl

    def draw(self) -> None:
        from .. import render

        target, pole = self._state()
        limb = self._solve(target, pole)
        self.limb = limb
        r = limb.result
        P = np.asarray(r.positions)
        reach = float(np.linalg.norm(P[1] - P[0]) + np.linalg.norm(P[2] - P[1]))
        far = float(np.linalg.norm(np.asarray(target, dtype=float) - P[0]))
        if r.converged:
            self.info.value = (f"reached (error {r.error:.1e}): the hip turns {r.angles[0]:.3f} rad off the line to the "
                               f"target, toward the pole, and the knee bends {r.angles[1]:.3f} rad")
        else:
            self.info.value = (f"out of reach: the target is {far:.2f} from the hip and the leg reaches {reach:.2f}, "
                               f"so it points straight at it (knee bend {r.angles[1]:.3f} rad), {r.error:.2f} short")
        if self._pv is None:
            self.show_figure(self.image, tube_figure(limb.vertices, self.faces, r, target), dpi=80)
            return
        if self.view is not None and not self.view.png_frames:
            with self.view.hold_sync():
                self.view.marker = [float(x) for x in target]
                self.view.set_frame(self.asset.skinning_matrices_from(limb.world), "lbs", r.positions)
            still, self._still = self._still or not self.redraws.background, False
            if not still:
                self._settle.poke()
                return
        with render.RENDER_LOCK:
            if self._pl is None:
                self._pl = render.gl_call(self._plotter)
            for mesh, X in ((self._mesh, limb.vertices), (self._bones, r.positions),
                            (self._ball, self._ball_rest + np.asarray(target))):
                mesh.points[:] = X
                mesh.Modified()  # VTK re-reads the points only when told they changed
            self._pl.reset_camera_clipping_range()  # else a leg bent toward the camera is cut by the last frame's near plane
            rgb = render.offscreen_image(self._pl)
        # software GL: 1x keeps a frame fast (the page view draws its frames at 2x; this is its still)
        self.show_png(self.image, image_png(rgb), scale=1.0)


def tube_app(vtk: bool | None = None, background: bool | None = None) -> TubeApp:
    """Chapter 07's skinned leg (see :class:`TubeApp`); ``vtk=False`` draws with matplotlib."""
    return TubeApp(vtk, background=background)
