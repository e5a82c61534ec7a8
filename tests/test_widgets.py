"""coursekit.viz.widgets.base and the chapter apps on it: headless construction, one redraw per change,
PNGs at their natural size, coalesced redraws while a draw is in flight, and the Play player."""

from __future__ import annotations

import io
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import ShapeError
from coursekit.ik.skinned import two_bone_skinned
from coursekit.viz.figure import PNG_SIGNATURE, Figure, figure_png, image_png, png_size
from coursekit.viz.widgets import base

W = pytest.importorskip("ipywidgets")
Image = pytest.importorskip("PIL.Image")

TIMEOUT = 60.0  # seconds; only a hang guard


def _decoded_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == PNG_SIGNATURE
    with Image.open(io.BytesIO(png)) as im:
        im.load()  # a truncated or corrupt file fails here
        return im.size


def _px(n: float, dpi: int, scale: float = base.App.scale) -> int:
    # matplotlib's canvas is figsize * dpi pixels, truncated; apps draw at dpi * scale (high-DPI screens)
    return int(n * int(round(dpi * scale)))


# --------------------------------------------------------------------------------------------------
# every app: constructs headless; one change is one redraw of a valid PNG of the expected size
# --------------------------------------------------------------------------------------------------


def _sprite():
    app = ck.viz.widgets.ch01.sprite_player()
    return app, app.image, (_px(8.4, 66), _px(4.3, 66)), lambda: setattr(app.frame, "value", 3)


def _puppet():
    app = ck.viz.widgets.ch02.puppet_app()
    return app, app.image, (_px(8.6, 66), _px(4.5, 66)), lambda: setattr(app.time, "value", 0.5)


def _gimbal():
    app = ck.viz.widgets.ch02b.gimbal_app()
    return app, app.image, (_px(9.0, 72), _px(4.2, 72)), lambda: setattr(app.sliders["beta"], "value", 90)


def _combine():
    app = ck.viz.widgets.ch03.combine_app()
    # constrained layout: the canvas is still figsize * dpi
    return app, app.image, (_px(5.6, 72), _px(4.6, 72)), lambda: setattr(app.sliders["elbow rot"], "value", 30)


def _bind_pose():
    app = ck.viz.widgets.ch04.bind_pose_app()
    return app, app.image, (_px(11.0, 90), _px(3.9, 90)), lambda: setattr(app.sliders["l_elbow"], "value", 45)


def _rigid():
    app = ck.viz.widgets.ch05.rigid_skinning_app(size=(160, 120), backend="matplotlib")
    return app, app.image, (320, 240), lambda: setattr(app.time, "value", 0.5)


def _weighted():
    app = ck.viz.widgets.ch06.weighted_skinning_app(ck.data.character(), size=(200, 160), backend="matplotlib")
    return app, app.image, (400, 320), lambda: setattr(app.method, "value", "rigid")


def _dual():
    app = ck.viz.widgets.ch08.dual_playground("x**3 - 2*x", 2.0)
    return app, app.image, (_px(5.5, 80), _px(3.6, 80)), lambda: setattr(app.x, "value", 1.5)


def _ik():
    app = ck.viz.widgets.ch07.ik_app()
    return app, app.image, (_px(10, 80), _px(4.5, 80)), lambda: setattr(app.tx, "value", 0.3)


def _path():
    app = ck.viz.widgets.ch07.path_app(points=300)
    return app, app.image, (_px(7, 80), _px(4.5, 80)), lambda: setattr(app.frame, "value", 150)


def _tube():
    app = ck.viz.widgets.ch07.tube_app(vtk=False)
    return app, app.image, (_px(6, 80), _px(5, 80)), lambda: setattr(app.sliders["x"], "value", 1.0)


def _candy():
    app = ck.viz.widgets.ch09.candy_wrapper_app(backend="matplotlib")
    return app, app.view, (_px(10.25, 80), _px(3.75, 80)), lambda: setattr(app.angle, "value", 90.0)


#: The largest CSS size a figure may have for it and its controls to fit a 1280 x 800 window together
#: (JupyterLab's output area there is about 1100 px wide; the menu, tabs and toolbar take about 110 px
#: of the height, and an app's controls up to 200 px). The browser test checks the real layout.
FIT_CSS = (1100, 560)

APPS = {"ch01": _sprite, "ch02": _puppet, "ch02b": _gimbal, "ch03": _combine, "ch04": _bind_pose, "ch05": _rigid, "ch06": _weighted,
        "ch07-ik": _ik, "ch07-path": _path, "ch07-tube": _tube, "ch08": _dual, "ch09": _candy}


@pytest.mark.parametrize("chapter", sorted(APPS))
def test_app_constructs_headless_and_redraws_once_per_change(chapter):
    app, image, size, change = APPS[chapter]()
    assert isinstance(app, base.App) and not app.redraws.background  # no kernel here: draws run in the caller
    assert app.redraws.count == 1  # the first frame, drawn by the constructor
    first = image.value
    assert _decoded_size(first) == png_size(first) == size
    scale = 2.0  # every app's image, the 3D views' too, is drawn at twice its CSS size
    assert app.scale == scale
    css = (size[0] / scale, size[1] / scale)
    # natural size, never wider; the height follows the width when a narrow page scales it down
    assert image.layout.width == f"{css[0]:g}px" and image.layout.max_width == "100%" and image.layout.height == "auto"
    assert app.css_size(image) == pytest.approx(css)
    assert css[0] <= FIT_CSS[0] and css[1] <= FIT_CSS[1], f"{chapter}: a {css} px figure does not fit beside its controls"
    assert "application/vnd.jupyter.widget-view+json" in app._repr_mimebundle_()
    change()
    assert app.redraws.count == 2  # exactly one redraw for one change
    after = image.value
    assert after != first and _decoded_size(after) == size
    assert app.wait(TIMEOUT) and app.redraws.idle()
    assert app.errors == []


def _looks_like_figure(png: bytes, fig, dpi: int = 160) -> bool:
    """The app's frame (a LiveFigure: its artists blitted over a cached background) shows ``fig`` drawn from scratch.

    Not byte for byte (another PNG writer; a frame's artists go over the background, so where they
    cross a spine or a legend they are on top): at most 0.02 % of the pixels differ by more than 2
    levels (these states differ in none; one point further along the path differs in 2 %).
    """
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(io.BytesIO(figure_png(fig, dpi=dpi))).convert("RGB"), dtype=int)
    return a.shape == b.shape and (np.abs(a - b).max(axis=2) > 2).mean() <= 0.0002


def test_ik_app_solves_with_every_solver_and_reports_the_picked_one():
    app = ck.viz.widgets.ch07.ik_app()
    assert set(app.results) == set(ck.ik.METHODS) and app.status.value.startswith("<b>dls</b>: converged=True")
    n, first = app.redraws.count, app.image.value
    app.method.value = "ccd"
    assert app.redraws.count == n + 1 and app.status.value.startswith("<b>ccd</b>") and app.image.value != first
    app.use_limits.value = False  # the free arm: the same target, solved without limits
    assert app.redraws.count == n + 2
    target = [app.tx.value, app.ty.value]
    expected = ck.ik.solve(app.free, target, method="ccd", record=True)
    np.testing.assert_array_equal(app.results["ccd"].angles, expected.angles)
    # the figure it shows is ik_figure's for that state, drawn the same way
    fig = ck.viz.widgets.ch07.ik_figure(app.free, target, app.results, "ccd")
    assert _looks_like_figure(app.image.value, fig)


def test_path_app_draws_the_slider_point_and_retraces_on_a_new_solver():
    app = ck.viz.widgets.ch07.path_app(points=200)
    # the slider is the 1-based point index (the figure's title counts the same way)
    assert (app.frame.min, app.frame.max, app.frame.value) == (1, 200, 1)
    assert app.trace.angles.shape == (200, 3) and "all 200 points" in app.info.value
    n = app.redraws.count
    app.frame.value = 120
    assert app.redraws.count == n + 1
    direct = ck.viz.widgets.ch07.path_figure(app.chain, app.path, app.trace, 119, app.pen_down)
    assert _looks_like_figure(app.image.value, direct)
    app.solver.value = "fabrik"  # one re-trace, one redraw
    assert app.redraws.count == n + 2 and app.info.value.startswith("fabrik:")
    again = ck.ik.trace_path(app.chain, app.path, method="fabrik")
    np.testing.assert_array_equal(app.trace.angles, again.angles)


def test_path_app_plays_through_its_player():
    app = ck.viz.widgets.ch07.path_app(points=200)
    assert isinstance(app.player, base.Player) and app.play is app.player.play and app.player.interval == 50
    # 160 points a second (the word of 1210 points in 7.6 s), about the 10 points per 60 ms it was
    assert app.points_per_tick / app.player.dt == 160
    step = app.points_per_tick
    n = app.redraws.count

    def shown(point):  # the figure at a 1-based point, drawn as the app draws it
        return ck.viz.widgets.ch07.path_figure(app.chain, app.path, app.trace, point - 1, app.pen_down)

    app.player.tick(3)  # three ticks that arrived together: three steps along the path, one frame
    assert app.frame.value == 1 + 3 * step and app.redraws.count == n + 1  # the slider moved without a draw of its own
    assert _looks_like_figure(app.image.value, shown(1 + 3 * step))
    app.play.playing = True
    app.player.tick(1000)  # far past the end: stops on the last point (and the stop redraws its readouts once)
    assert app.frame.value == 200 and not app.play.playing and app.redraws.count == n + 3
    assert _looks_like_figure(app.image.value, shown(200))
    app.play.value = 0  # the stop button: back to 0 moves nothing, draws nothing
    assert app.frame.value == 200 and app.redraws.count == n + 3
    app.player.tick(1)  # Play after the end writes the word again from the first point
    assert app.frame.value == 1 + step and app.redraws.count == n + 4 and app.player.ticks == 1004
    app.frame.value = 150  # the slider still seeks, and Play goes on from there
    app.player.tick(2)
    assert app.frame.value == 150 + 2 * step and _looks_like_figure(app.image.value, shown(150 + 2 * step))
    assert app.errors == []


def test_path_app_ticks_during_a_slow_draw_collapse_into_one_more_frame():
    app = ck.viz.widgets.ch07.path_app(points=300, background=True)
    real_draw = app.draw
    gate = _Gated(lambda: app.frame.value)

    def slow_draw():
        gate()
        real_draw()

    app.draw = slow_draw
    app.player.tick(1)  # starts a draw on the drawer thread, which blocks in the gate
    assert gate.started.wait(TIMEOUT)
    for _ in range(12):  # Play ticks while that frame is drawn: each moves the point on at once
        app.player.tick(1)
    assert app.frame.value == 1 + 13 * app.points_per_tick and app.redraws.count == 1
    gate.release.set()
    assert app.wait(TIMEOUT) and app.errors == []
    assert app.redraws.count - 1 <= 2 and gate.most_active == 1  # skipped, not queued
    last = 1 + 13 * app.points_per_tick
    assert gate.drawn[-1] == last
    direct = ck.viz.widgets.ch07.path_figure(app.chain, app.path, app.trace, last - 1, app.pen_down)
    assert _looks_like_figure(app.image.value, direct)


def test_tube_app_poses_the_leg_it_draws():
    app = ck.viz.widgets.ch07.tube_app(vtk=False)
    assert app.backend == "matplotlib" and app.info.value.startswith("reached")
    app.pole.value = (0.0, 0.0, 1.0)
    assert app.redraws.count == 2
    limb = two_bone_skinned(ck.data.tube(bones=2), [2.0, 2.5, 0.5], (0.0, 0.0, 1.0))
    np.testing.assert_array_equal(app.limb.vertices, limb.vertices)
    app.sliders["x"].value = 4.5  # |target| > 4: out of reach, drawn all the same
    assert app.redraws.count == 3 and app.info.value.startswith("out of reach") and app.errors == []


def test_tube_app_in_the_background_draws_the_last_target():
    app = ck.viz.widgets.ch07.tube_app(vtk=False, background=True)
    assert app.redraws.background
    for x in np.arange(-2.0, 2.01, 0.5):  # nine quick moves, drawn on the drawer thread
        app.sliders["x"].value = float(x)
    assert app.wait(TIMEOUT) and app.errors == []
    assert 2 <= app.redraws.count <= 10
    final = two_bone_skinned(app.asset, [2.0, 2.5, 0.5], app.pole.value)
    np.testing.assert_array_equal(app.limb.vertices, final.vertices)
    assert figure_png(ck.viz.widgets.ch07.tube_figure(final.vertices, app.faces, final.result, [2.0, 2.5, 0.5]),
                      dpi=160) == app.image.value


def test_tube_app_renders_with_pyvista_where_vtk_can():
    if not ck.viz.render.available():
        pytest.skip("VTK cannot render off screen here")
    app = ck.viz.widgets.ch07.tube_app()
    assert app.backend == "pyvista" and app.redraws.count == 1
    size = ck.viz.widgets.ch07.TubeApp.size
    first = app.image.value
    assert _decoded_size(first) == size and app.image.layout.width == f"{size[0]}px"
    app.sliders["y"].value = -1.0
    assert app.redraws.count == 2 and app.image.value != first and _decoded_size(app.image.value) == size


def test_gbot_app_is_on_the_base(shared_data):
    app = ck.viz.widgets.ch02.gbot_app()
    assert app.scene is not None and app.redraws.count == 1
    size = (_px(3.6, 100), _px(4.4, 100))
    assert png_size(app.image.value) == size and app.css_size(app.image) == (360, 440)
    # beside its controls (a column on the left), not under them: the two fit a 1280 x 800 window
    assert isinstance(app.widget, W.HBox) and app.widget.children[1] is app.image
    assert app.play in app.widget.children[0].children and app.time in app.widget.children[0].children
    app.time.value = 0.5
    assert app.redraws.count == 2 and _decoded_size(app.image.value) == size
    app.animation.value = "run" if "run" in app.scene.animations else app.animation.value
    assert app.time.value == 0.0 and app.redraws.count == 3
    app.player.tick(2)
    assert np.isclose(app.time.value, 2 * app.player.dt % app.time.max) and app.redraws.count == 4


# --------------------------------------------------------------------------------------------------
# coalescing
# --------------------------------------------------------------------------------------------------


class _Gated:
    """A draw that blocks until released, recording the state it drew."""

    def __init__(self, read):
        self.read = read
        self.drawn: list = []
        self.started = threading.Event()
        self.release = threading.Event()
        self.active = 0
        self.most_active = 0
        self._lock = threading.Lock()

    def __call__(self):
        with self._lock:
            self.active += 1
            self.most_active = max(self.most_active, self.active)
        try:
            self.started.set()
            assert self.release.wait(TIMEOUT), "the test never released the draw"
            self.drawn.append(self.read())
        finally:
            with self._lock:
                self.active -= 1


def test_rapid_changes_during_a_slow_draw_collapse_into_one_more_draw():
    app = ck.viz.widgets.ch04.bind_pose_app(background=True)
    assert app.redraws.background and app.redraws.count == 1
    slider = app.sliders["l_elbow"]
    real_draw = app.draw
    gate = _Gated(lambda: slider.value)

    def slow_draw():
        gate()
        real_draw()

    app.draw = slow_draw
    slider.value = 5  # starts a draw on the drawer thread, which blocks in the gate
    assert gate.started.wait(TIMEOUT)
    for v in range(10, 100, 5):  # 18 changes while that draw is in flight: each returns at once
        slider.value = v
    assert app.redraws.count == 1 and not app.redraws.idle()
    gate.release.set()
    assert app.wait(TIMEOUT)
    assert app.redraws.count - 1 <= 2  # the one in flight, and one more for everything after it
    assert gate.drawn[-1] == 95 and gate.most_active == 1
    # the last frame is the final state's: the same PNG as an app drawn at 95 degrees directly
    direct = ck.viz.widgets.ch04.bind_pose_app()
    direct.sliders["l_elbow"].value = 95
    assert app.png == direct.png and app.image.value == direct.png
    k = app.skeleton.hierarchy.index("l_elbow")
    np.testing.assert_allclose(app.state.local_poses.rotation[k],
                               ck.transforms.quat_from_axis_angle([0, 0, 1], np.radians(95)), atol=1e-12)


def test_inline_requests_from_other_threads_coalesce_too():
    state = {"v": 0}
    gate = _Gated(lambda: state["v"])
    r = base.CoalescedRedraw(gate, background=False)
    t = threading.Thread(target=r.request)
    t.start()  # this thread draws (inline), blocked in the gate
    assert gate.started.wait(TIMEOUT)
    for v in range(1, 30):
        state["v"] = v
        r.request()  # a draw is in flight: returns at once, no second drawer
    gate.release.set()
    t.join(TIMEOUT)
    assert not t.is_alive() and r.idle()
    assert r.count == 2 and gate.drawn == [29, 29] and gate.most_active == 1


@settings(max_examples=25)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=30))
def test_coalescer_never_overlaps_draws_and_always_draws_the_last_request(script):
    """Requests from 4 threads at once (each in a random order of yields): draws never overlap, there
    are never more draws than requests, and once all are served the last state drawn is the last set."""
    lock = threading.Lock()
    state = {"v": -1}
    drawn, active = [], [0, 0]

    def draw():
        with lock:
            active[0] += 1
            active[1] = max(active)
            v = state["v"]
        for _ in range(v % 3):  # give other threads a chance to request mid-draw
            threading.Event().wait(0.0005)
        with lock:
            drawn.append(v)
            active[0] -= 1

    r = base.CoalescedRedraw(draw, background=True)
    counter = iter(range(10**6))

    def worker(steps):
        for _, pause in steps:
            with lock:
                state["v"] = next(counter)
            r.request()
            if pause:
                threading.Event().wait(0.0002 * pause)

    threads = [threading.Thread(target=worker, args=([s for s in script if s[0] == i],)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(TIMEOUT)
    assert r.wait(TIMEOUT)
    assert active[1] == 1
    assert 1 <= len(drawn) <= len(script) and r.count == len(drawn)
    assert drawn[-1] == state["v"]


def test_a_failing_background_draw_is_reported_and_the_app_keeps_drawing():
    app = ck.viz.widgets.ch03.combine_app(background=True)
    real_draw = app.draw

    def broken():
        raise ck.errors.ShapeError("drawing failed on purpose")

    app.draw = broken
    app.sliders["elbow rot"].value = 10
    assert app.wait(TIMEOUT)
    assert [str(e) for e in app.errors] == ["drawing failed on purpose"]
    assert "ShapeError: drawing failed on purpose" in app.readout.value
    app.draw = real_draw
    app.sliders["elbow rot"].value = 20
    assert app.wait(TIMEOUT) and "apart by" in app.readout.value and app.redraws.count == 3


def test_an_inline_draw_raises_to_its_caller():
    class Broken(base.App):
        def draw(self):
            raise ck.errors.ShapeError("no")

    app = Broken(background=False)
    with pytest.raises(ck.errors.ShapeError):
        app.start()
    assert app.redraws.idle()  # and it can be asked again
    with pytest.raises(NotImplementedError, match="must say how it draws"):
        base.App(background=False).start()


def test_a_failed_inline_draw_leaves_the_redraw_idle_even_with_requests_pending():
    started, release, errors = threading.Event(), threading.Event(), []

    def draw():
        started.set()
        assert release.wait(TIMEOUT)
        raise ShapeError("the draw failed")

    r = base.CoalescedRedraw(draw, background=False)

    def caller():
        try:
            r.request()
        except ShapeError as e:
            errors.append(e)

    t = threading.Thread(target=caller)
    t.start()
    assert started.wait(TIMEOUT)
    r.request()  # while the failing draw is in flight: returns at once
    release.set()
    t.join(TIMEOUT)
    assert len(errors) == 1 and r.count == 1
    assert r.idle() and r.wait(TIMEOUT)  # nothing left waiting for a drawer that is gone
    started.clear()
    release.set()
    with pytest.raises(ShapeError):
        r.request()  # and the next request draws again
    assert r.count == 2 and r.idle()


# --------------------------------------------------------------------------------------------------
# the player
# --------------------------------------------------------------------------------------------------


def test_player_advances_by_ticks_and_redraws_once_per_batch():
    app = ck.viz.widgets.ch01.sprite_player(durations=0.1, interval=100)
    assert isinstance(app.player, base.Player) and app.play is app.player.play
    assert app.player.dt == pytest.approx(0.1)
    n = app.redraws.count
    app.player.tick(3)  # three ticks that arrived together: three controller updates, one frame
    assert app.controller.time == pytest.approx(0.3) and app.controller.current == 3
    assert app.frame.value == 3 and app.redraws.count == n + 1  # the slider followed without a redraw of its own
    assert "current = 3" in app.readout.value
    app.rate.value = -1.0  # a rate is no frame: nothing to redraw until the next tick
    assert app.redraws.count == n + 1
    app.player.tick()
    assert app.controller.current == 2 and app.redraws.count == n + 2
    app.play.value = 0  # the stop button: back to 0 advances nothing
    assert app.controller.current == 2 and app.redraws.count == n + 2
    app.player.tick(1)  # counting starts again from 0
    assert app.controller.current == 1 and app.player.ticks == 5


@pytest.mark.parametrize("make, slider, playhead", [
    (lambda: ck.viz.widgets.ch01.sprite_player(durations=0.1, interval=100), "frame", lambda a: a.controller.current),
    (lambda: ck.viz.widgets.ch02.puppet_app(), "time", lambda a: a.rig.skeleton_controller.time)])
def test_the_playhead_slider_moves_with_the_figure_not_with_the_tick(make, slider, playhead):
    app = make()
    drawn = []
    draw = app.draw
    app.draw = lambda: None  # a drawer thread that has not got round to the ticks' frame yet
    app.player.tick(3)
    assert getattr(app, slider).value == 0 and playhead(app) != 0  # the figure shows tick 0: so does the slider
    app.draw = lambda: (draw(), drawn.append(playhead(app)))
    app.redraw()
    assert drawn and getattr(app, slider).value == pytest.approx(playhead(app))
    assert app.redraws.count == 3  # the first frame, the skipped one, this one: setting the slider drew nothing more


def test_the_pages_echo_of_a_playhead_is_not_a_seek():
    """The page's slider sends a value the kernel set back, snapped to its step (0.35000000000000003 comes
    back as 0.35): that must not move the model (it would jump the puppet, and every frame sent ahead
    would be wrong); a student's step does. While playing, the slider sends no continuous updates at all
    (an echo could cross the next set), and after the Play it does again."""
    app = ck.viz.widgets.ch02.puppet_app()
    assert app.time.continuous_update
    app.play.playing = True
    assert not app.time.continuous_update
    app.player.tick(7)
    app.play.playing = False
    assert app.time.continuous_update
    t, step = app.rig.skeleton_controller.time, app.time.step
    assert app.time.value == t == 0.35000000000000003
    n = app.redraws.count
    app.time.value = 0.35  # the page's echo
    assert app.rig.skeleton_controller.time == t and app.redraws.count == n
    app.time.value = 0.35 + step  # a student's arrow key: one step on from where the slider shows
    assert app.rig.skeleton_controller.time == pytest.approx(0.35 + step) and app.redraws.count == n + 1
    app.time.value = 0.35  # and back: the echo's value is forgotten once the student moved the slider
    assert app.rig.skeleton_controller.time == pytest.approx(0.35) and app.redraws.count == n + 2


def test_a_swept_slider_is_quiet_while_playing_too():
    app = ck.viz.widgets.ch07.path_app(points=300)
    app.play.playing = True
    app.player.tick()
    assert not app.frame.continuous_update
    app.play.playing = False
    assert app.frame.continuous_update


def test_player_step_plays_without_the_play_and_checks_its_input():
    app = ck.viz.widgets.ch01.sprite_player(durations=0.1, interval=100)
    n, value = app.redraws.count, app.play.value
    app.step(0.1, 3)  # the app's step is its player's
    assert app.controller.time == pytest.approx(0.3) and app.frame.value == 3 and app.redraws.count == n + 1
    app.player.step(ticks=2)  # default dt: the Play's interval
    assert app.controller.current == 5 and app.player.ticks == 5 and app.play.value == value
    for bad in (dict(ticks=0), dict(ticks=-1), dict(ticks=1.5), dict(ticks=True), dict(dt=float("nan")),
                dict(dt=float("inf")), dict(dt="0.1")):
        with pytest.raises(ck.errors.AnimationError, match="Player.step"):
            app.player.step(**bad)
    assert app.controller.current == 5 and app.redraws.count == n + 2  # nothing moved on bad input


def test_ticks_that_arrive_together_land_where_single_ticks_do():
    # an update per tick with the tick's own dt: 3 ticks at once are 0.1 + 0.1 + 0.1, bit for bit, not
    # 3 * (0.3 / 3) = 3 * 0.10000000000000002 (a keyframe boundary could move by that)
    together, single = (ck.viz.widgets.ch01.sprite_player(durations=0.1, interval=100) for _ in range(2))
    for k in (3, 6, 12, 24, 41):
        together.player.tick(k)
        for _ in range(k):
            single.player.tick(1)
        assert together.controller.time == single.controller.time
        assert together.controller.current == single.controller.current and together.readout.value == single.readout.value
    with pytest.raises(ck.errors.AnimationError, match="either advance"):
        base.Player(together, advance=lambda s, k: None, update=lambda dt: None)
    with pytest.raises(ck.errors.AnimationError, match="either advance"):
        base.Player(together)


def test_puppet_player_moves_every_controller():
    app = ck.viz.widgets.ch02.puppet_app()
    times = [c.time for c in app.rig.controllers]
    app.player.tick(4)
    dt = 4 * app.player.dt
    assert all(c.time == pytest.approx((t + dt) % c.total_duration) for c, t in zip(app.rig.controllers, times))
    assert app.time.value == pytest.approx(app.rig.skeleton_controller.time)


def test_candy_player_stops_at_the_end_of_the_range_and_starts_over():
    app = ck.viz.widgets.ch09.candy_wrapper_app(degrees=340.0, backend="matplotlib")
    app.play.playing = True
    # 20 ticks a second, a slider step of 2 degrees each: 40 degrees a second, about the 5 degrees per 120 ms it was
    assert app.player.interval == 50 and app.angle.step == 2.0
    app.player.tick(1)
    assert app.angle.value == 342.0
    app.player.tick(10)
    assert app.angle.value == 360.0 and not app.play.playing
    app.player.tick(1)
    assert app.angle.value == 2.0  # played to the end before: from the start again


# --------------------------------------------------------------------------------------------------
# showing images
# --------------------------------------------------------------------------------------------------


def test_an_empty_image_is_hidden_not_broken():
    app = ck.viz.widgets.ch08.dual_playground()
    assert app.image.layout.display is None
    app.expression.value = "log("
    assert "cannot read" in app.result.value
    assert app.image.value == b"" and app.image.layout.display == "none"
    app.expression.value = "x * x"
    assert app.image.layout.display is None and _decoded_size(app.image.value) == (880, 576)


def test_high_dpi_scale_draws_more_pixels_into_the_same_css_size():
    class Sharp(base.App):
        scale = 2.0

        def __init__(self):
            super().__init__(background=False)
            self.image = self.image_widget()
            self.widget = self.image
            self.start()

        def draw(self):
            self.show_figure(self.image, Figure(figsize=(2.0, 1.0)), dpi=50)

    app = Sharp()
    assert png_size(app.image.value) == (200, 100) and app.image.layout.width == "100px"
    assert app.css_size(app.image) == (100, 50)
    app.show_png(app.image, image_png(np.zeros((30, 40, 3), np.uint8)), scale=1.0)  # a 1x frame: shown 1:1
    assert app.image.layout.width == "40px" and app.css_size(app.image) == (40, 30)


def test_figure_png_image_png_and_png_size():
    fig = Figure(figsize=(2.0, 1.5))
    fig.add_subplot().plot([0, 1], [1, 0])
    png = figure_png(fig, dpi=40)
    assert png_size(png) == _decoded_size(png) == (80, 60)
    rgb = np.zeros((7, 5, 3), np.uint8)
    rgb[2, 3] = (255, 0, 0)
    png = image_png(rgb)
    assert png_size(png) == (5, 7)
    with Image.open(io.BytesIO(png)) as im:
        assert np.array_equal(np.asarray(im.convert("RGB")), rgb)  # lossless
    assert png_size(image_png(np.zeros((3, 4, 4), np.uint8))) == (4, 3)
    for bad in (np.zeros((3, 4), np.uint8), np.zeros((3, 4, 3)), np.zeros((0, 4, 3), np.uint8)):
        with pytest.raises(ShapeError, match="uint8 image"):
            image_png(bad)
    for bad in (b"", b"GIF89a" + bytes(30), PNG_SIGNATURE + bytes(16)):
        with pytest.raises(ShapeError, match="not a PNG"):
            png_size(bad)


def test_figures_display_once_as_png():
    fig = ck.viz.plot_identity_deviation(np.repeat(np.eye(4)[None], 3, axis=0), ["a", "b", "c"])
    assert isinstance(fig, Figure) and fig._repr_png_()[:8] == PNG_SIGNATURE
    # the sheet figures keep their own class (its name is in the notebooks' stored text) at 90 dpi
    sheet = ck.viz.plot_images([np.zeros((4, 4, 3))])
    assert type(sheet).__name__ == "_PngFigure" and isinstance(sheet, Figure) and sheet.png_dpi == 90


# --------------------------------------------------------------------------------------------------
# the package's shape
# --------------------------------------------------------------------------------------------------


def test_every_viz_module_declares_all_and_exports_what_it_defines():
    import importlib
    import inspect
    import pkgutil

    import coursekit.viz as viz

    names = ["coursekit.viz"] + [m.name for m in pkgutil.walk_packages(viz.__path__, "coursekit.viz.")]
    assert "coursekit.viz.widgets.base" in names and "coursekit.viz.figure" in names
    for name in names:
        mod = importlib.import_module(name)
        assert isinstance(getattr(mod, "__all__", None), (list, tuple)), f"{name} has no __all__"
        for n in mod.__all__:
            assert hasattr(mod, n), f"{name}.__all__ names {n}, which is not there"
        own = [n for n, v in vars(mod).items() if not n.startswith("_") and (inspect.isfunction(v) or inspect.isclass(v))
               and getattr(v, "__module__", "") == name]
        missing = sorted(set(own) - set(mod.__all__))
        assert not missing, f"{name} defines public {missing} but leaves them out of __all__"


def test_moved_computations_keep_their_old_names():
    from coursekit.skinning import measure

    tube = ck.viz.candy_tube(rings_per_bone=4, segments=12)
    assert ck.viz.mesh_volume is measure.mesh_volume and ck.viz.identity_deviation is measure.identity_deviation
    assert ck.viz.joint_weights is measure.joint_weights and ck.viz.CandyMeasure is measure.CandyMeasure
    a, b = ck.viz.candy_measure(tube, [0.0, 90.0]), measure.candy_measure(tube, [0.0, 90.0])
    np.testing.assert_array_equal(a.lbs_radius, b.lbs_radius)
    np.testing.assert_allclose(a.lbs_radius, [1.0, abs(np.cos(np.radians(45)))], rtol=0.05)
    assert ck.viz.candy_measure(degrees=[0.0]).dqs_volume[0] == pytest.approx(1.0)  # the default tube
    from coursekit.numbers import finite_difference as fd

    assert ck.viz.finite_difference_errors is fd.finite_difference_errors
    asset, V, r = ck.viz.ik_skinned_tube([1.0, 2.0, 0.5], (0.0, 1.0, 0.0))  # the default two-bone tube
    limb = two_bone_skinned(asset, [1.0, 2.0, 0.5], (0.0, 1.0, 0.0))
    np.testing.assert_array_equal(V, limb.vertices)
    assert r.converged and set(ck.viz.COLORS) == set(ck.ik.METHODS)


def test_the_dual_playground_tabulates_finite_differences():
    from coursekit.numbers.finite_difference import finite_differences

    app = ck.viz.widgets.ch08.dual_playground("x**3 - 2*x", 2.0)
    d = finite_differences(lambda x: x**3 - 2 * x, 2.0, app.STEPS)
    assert "f'(2) = <b>10</b>" in app.result.value and app.result.value.count("<tr>") == len(app.STEPS) + 1
    for h, fwd, err in zip(d.steps, d.forward, d.forward_error):
        assert f"<td>{h:.0e}</td><td>{fwd:.12g}</td><td>{err:.1e}</td>" in app.result.value


def test_no_widget_module_keeps_state_keyed_by_widget_ids():
    import inspect
    import pkgutil

    import coursekit.viz.widgets as widgets

    modules = [m.name for m in pkgutil.iter_modules(widgets.__path__)]
    assert {"base", "ch07"} <= set(modules)  # every module, none exempt
    for ch in modules:
        src = inspect.getsource(getattr(widgets, ch))
        for banned in ("id(out)", "_DRAW_STATE", "matplotlib.pyplot", "W.Output", ".clear_output(", "display("):
            assert banned not in src, f"{ch} uses {banned}"


# --------------------------------------------------------------------------------------------------
# 3D framing: the camera frames the whole character over its whole clip
# --------------------------------------------------------------------------------------------------


def _clip_frames(app):
    """Every skinned point set the app's slider can show for its current clip (an independent sampling)."""
    d = app._duration()
    for t in np.linspace(0.0, d, int(round(d * app.fps)) + 1):
        yield np.concatenate(app.asset.skinned_positions(app._clip(), float(t), method=app.method.value))


def _projected_pyvista(app, pts):
    cam = app.scene.plotter.renderer.GetActiveCamera()
    w, h = app.scene.plotter.window_size
    m = cam.GetCompositeProjectionTransformMatrix(w / h, -1, 1)
    M = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
    clip = np.c_[pts, np.ones(len(pts))] @ M.T
    return clip[:, :2] / clip[:, 3:]  # normalized device coordinates: the view is [-1, 1]^2


def _projected_mpl(app, pts):
    from mpl_toolkits.mplot3d import proj3d

    ax, fig = app.scene.ax, app.scene.figure
    fig.canvas.draw()
    q = app.scene._q(pts)
    x, y, _ = proj3d.proj_transform(q[:, 0], q[:, 1], q[:, 2], ax.get_proj())
    px = ax.transData.transform(np.c_[x, y])
    W_, H_ = fig.canvas.get_width_height()
    return np.c_[2 * px[:, 0] / W_ - 1, 2 * px[:, 1] / H_ - 1]  # the figure as [-1, 1]^2


@pytest.mark.parametrize("backend", ["matplotlib", "pyvista"])
def test_the_camera_frames_every_frame_of_every_clip(backend):
    if backend == "pyvista" and not ck.viz.render.available():
        pytest.skip("VTK cannot render off screen here")
    app = ck.viz.widgets.ch06.weighted_skinning_app(ck.data.character(), size=(280, 220), backend=backend)
    project = _projected_pyvista if backend == "pyvista" else _projected_mpl
    for clip in app.animation.options:  # "wave" raises a hand above the first frame's box
        app.animation.value = clip
        for pts in _clip_frames(app):
            ndc = project(app, pts)
            assert np.all(np.abs(ndc) <= 1.0), f"{clip}: a vertex projects to {ndc[np.abs(ndc).max(1).argmax()]}"
    box = app.bounds()
    assert np.all(box[0] <= np.min(list(_clip_frames(app)), axis=(0, 1)))
    assert np.all(box[1] >= np.max(list(_clip_frames(app)), axis=(0, 1)))


def test_clip_bounds_of_the_base_pose_is_the_base_pose_box():
    asset = ck.data.character()
    pts = np.concatenate(asset.skinned_positions(None, 0.0))
    np.testing.assert_allclose(ck.viz.widgets.ch06.clip_bounds(asset, None), [pts.min(0), pts.max(0)])
