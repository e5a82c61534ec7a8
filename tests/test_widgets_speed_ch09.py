"""Chapter 09's candy-wrapper app drawn fast: the plot is a LiveFigure whose frames look like the lesson's figure
drawn from scratch, its background is drawn once per motion over the slider's whole range, the 3D view's
frames in a live kernel skip multisampling and the antialiased still follows once nothing moves."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import coursekit as ck
from coursekit.errors import ShapeError
from coursekit.viz import dq as D
from coursekit.viz.figure import Figure, figure_png
from coursekit.viz.widgets import ch09

pytest.importorskip("ipywidgets")

TIMEOUT = 60.0  # seconds; only a hang guard


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _differing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    assert a.shape == b.shape
    return np.abs(a - b).max(axis=2) > 0


def _lesson_sweep(app, motion: str, degrees: float | None) -> np.ndarray:
    """The plot as the lesson draws it, in one go, at the app's size and pixel density."""
    fig = D.plot_candy_sweep(app._measures[motion], mark=degrees, fig=Figure(figsize=(app.size[0] / 80, 2.6)))
    return pixels(figure_png(fig, dpi=int(80 * app.scale)))


# --------------------------------------------------------------------------------------------------
# the mark: a vertical line with gaps behind the legends and spines
# --------------------------------------------------------------------------------------------------


def test_mark_without_gaps_is_one_full_height_line_per_axes():
    fig = Figure()
    axes = fig.subplots(1, 2)
    lines = D.draw_candy_mark(axes, 37.0)
    assert len(lines) == 2
    for ax, line in zip(axes, lines):
        assert line.axes is ax and list(line.get_xdata()) == [37.0, 37.0] and list(line.get_ydata()) == [0.0, 1.0]


_span = st.tuples(st.floats(-0.5, 1.5), st.floats(0.0, 0.8)).map(lambda t: (t[0], t[0] + t[1]))


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 360.0), st.lists(st.tuples(st.floats(0.0, 360.0), st.floats(0.0, 200.0), _span), max_size=4))
def test_mark_leaves_out_exactly_the_boxes_at_its_angle(degrees, raw):
    boxes = [(x0, x0 + w, y0, y1) for x0, w, (y0, y1) in raw]
    fig = Figure()
    ax = fig.add_subplot()
    lines = D.draw_candy_mark([ax], degrees, gaps=[boxes])
    spans = [tuple(line.get_ydata()) for line in lines]
    assert all(0.0 <= a < b <= 1.0 for a, b in spans)
    active = [(y0, y1) for x0, x1, y0, y1 in boxes if x0 <= degrees <= x1]
    edges = {0.0, 1.0, *(y for span in active for y in span), *(y for span in spans for y in span)}
    # sample between the edges (a box's edge belongs to the box and to the line: ties are left out)
    for y in np.linspace(0.0, 1.0, 1001):
        if min(abs(y - e) for e in edges) < 1e-9:
            continue
        drawn = any(a < y < b for a, b in spans)
        hidden = any(y0 < y < y1 for y0, y1 in active)
        assert drawn != hidden, (y, spans, active)


def test_mark_needs_gaps_for_every_axes():
    fig = Figure()
    axes = fig.subplots(1, 2)
    with pytest.raises(ShapeError, match="one list .* per axes"):
        D.draw_candy_mark(axes, 10.0, gaps=[[]])


# --------------------------------------------------------------------------------------------------
# the plot: one background per motion, frames that look like the lesson's figure
# --------------------------------------------------------------------------------------------------


def test_plot_frames_look_like_the_lesson_figure_away_from_the_legends():
    app = ch09.candy_wrapper_app(degrees=150.0, backend="matplotlib")
    for motion, degrees in (("twist", 150.0), ("twist", 270.0), ("bend", 90.0)):
        app.motion.value = motion
        app.angle.value = degrees
        frame, lesson = pixels(app.plot.value), _lesson_sweep(app, motion, degrees)
        diff = _differing(frame, lesson)
        # only where the line meets the spines: there the lesson's spines are drawn over the line
        assert diff.sum() <= 32, (motion, degrees, diff.sum())
        rows = np.nonzero(diff.any(axis=1))[0]
        assert len(rows) <= 4


def test_plot_mark_passes_behind_the_legend():
    app = ch09.candy_wrapper_app(degrees=30.0, backend="matplotlib")
    frame, lesson = pixels(app.plot.value), _lesson_sweep(app, "twist", 30.0)
    diff = _differing(frame, lesson)
    live = app.sweeps["twist"]
    renderer = live.canvas.get_renderer()
    height = frame.shape[0]
    inside, legend = np.zeros_like(diff), np.zeros_like(diff)
    for ax in live.fig.axes:
        box = ax.get_legend().get_window_extent(renderer)
        top, bottom = int(height - box.y1), int(height - box.y0)
        inside[top - 3:bottom + 4, int(box.x0) - 3:int(box.x1) + 4] = True  # with the line's gap about it
        legend[top + 1:bottom, int(box.x0) + 1:int(box.x1)] = True
    spine_rows = np.zeros_like(diff)
    for ax in live.fig.axes:
        for y in (ax.bbox.y0, ax.bbox.y1):
            spine_rows[int(height - y) - 2:int(height - y) + 3] = True
    # the lesson's line shows faintly through the legend (alpha 0.8); the frame's leaves the legend alone
    assert diff[inside].sum() > 0
    assert not (diff & ~inside & ~spine_rows).any()
    # under the legend the frame shows the plot without the line: what the lesson's figure without a mark shows
    plain = _lesson_sweep(app, "twist", None)
    assert np.array_equal(frame[legend], plain[legend])


def test_a_sweep_over_both_ranges_draws_each_background_once():
    app = ch09.CandyApp(degrees=0.0, backend="matplotlib", size=(320, 120))  # small: the sweep is long
    seen, angles = set(), set()
    for motion in ("twist", "bend", "twist"):
        app.motion.value = motion
        lo, hi, step = app.RANGES[motion]
        for degrees in np.arange(lo, hi + step, 3 * step):
            app.angle.value = float(degrees)
            seen.add(app.plot.value)
            angles.add((motion, app.angle.value))
    assert set(app.sweeps) == {"twist", "bend"}
    assert {k: v.full_draws for k, v in app.sweeps.items()} == {"twist": 1, "bend": 1}
    assert len(seen) == len(angles) > 60  # every angle its own frame; the second twist sweep shows the first's again
    assert app.errors == []


def test_an_unchanged_plot_is_not_drawn_again():
    app = ch09.candy_wrapper_app(degrees=90.0, backend="matplotlib")
    live = app.sweeps["twist"]
    frames, png = live.frames, app.plot.value
    app.redraw()  # nothing changed
    assert app.redraws.count == 2 and live.frames == frames and app.plot.value is png


# --------------------------------------------------------------------------------------------------
# the 3D view
# --------------------------------------------------------------------------------------------------


def test_matplotlib_view_frames_look_like_the_lesson_figure():
    app = ch09.candy_wrapper_app(degrees=150.0, backend="matplotlib")
    for motion, degrees in (("twist", 150.0), ("bend", 60.0)):
        app.motion.value = motion
        app.angle.value = degrees
        fig = D.plot_candy_meshes(degrees, motion, app.asset, fig=Figure(figsize=(app.size[0] / 80, app.size[1] / 80)))
        diff = _differing(pixels(app.view.value), pixels(figure_png(fig, dpi=int(80 * app.scale))))
        assert diff.mean() < 1e-3, (motion, degrees, diff.mean())


class _NeverStill(ch09.CandyApp):
    settle = 600.0  # the still would come in 10 minutes: this test sees the fast frame alone


def test_live_kernel_frames_skip_multisampling_and_the_still_follows():
    if not ck.viz.render.available():
        pytest.skip("VTK cannot render off screen here")
    headless = ch09.candy_wrapper_app(degrees=100.0, backend="pyvista")
    assert headless.antialiased and headless._pl.render_window.GetMultiSamples() > 0
    still = pixels(headless.view.value)

    fast_app = _NeverStill(degrees=0.0, backend="pyvista", background=True)
    assert fast_app.antialiased  # the first frame, the cell's output, is the still
    fast_app.angle.value = 100.0
    assert fast_app.wait(TIMEOUT)
    assert not fast_app.antialiased and fast_app.redraws.count == 2
    fast = pixels(fast_app.view.value)
    assert fast.shape == still.shape and _differing(fast, still).any()
    # the same picture, only its edges differ: aliased against multisampled
    assert _differing(fast, still).mean() < 0.05
    fast_app.play.playing = True
    fast_app.player.tick(2)  # Play's frames are fast frames too
    assert fast_app.wait(TIMEOUT) and fast_app.angle.value == 104.0
    assert not fast_app.antialiased and fast_app.redraws.count == 3 and fast_app.errors == []

    app = ch09.candy_wrapper_app(degrees=0.0, backend="pyvista", background=True)
    app.angle.value = 100.0
    assert app.wait(TIMEOUT)
    plot = app.plot.value
    end = time.monotonic() + TIMEOUT
    while not app.antialiased and time.monotonic() < end:
        time.sleep(0.05)
    assert app.wait(TIMEOUT) and app.antialiased and app.redraws.count == 3
    assert np.array_equal(pixels(app.view.value), still)
    assert app.plot.value is plot  # the still redraws the view alone
    assert app.errors == []


def test_the_browsers_snapped_echo_of_an_angle_draws_nothing():
    app = ch09.candy_wrapper_app(degrees=180.0, backend="matplotlib")
    app.angle.value = 182.0
    n, view, plot = app.redraws.count, app.view.value, app.plot.value
    app.angle.value = 2 * 91.00000000000001  # what the slider's step arithmetic sends back for 182
    assert app.angle.value != 182.0 and app.redraws.count == n
    assert app.view.value is view and app.plot.value is plot
    app.angle.value = 184.0
    assert app.redraws.count == n + 1 and app.view.value != view
