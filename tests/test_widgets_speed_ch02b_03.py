"""Chapters 02b and 03's apps draw each frame over a cached background (LiveFigure): a frame shows what the
lesson's figure shows for the same state, the view never needs a full redraw while the sliders move, the
glyph cache draws the pixels Agg draws, and the batched gimbal axes agree with their closed form."""

from __future__ import annotations

import io
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import ShapeError
from coursekit.viz.figure import figure_png
from coursekit.viz.widgets import glyphs

W = pytest.importorskip("ipywidgets")
Image = pytest.importorskip("PIL.Image")


def pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB"), dtype=int)


def differing(a: bytes, b: bytes) -> np.ndarray:
    pa, pb = pixels(a), pixels(b)
    assert pa.shape == pb.shape
    return np.abs(pa - pb).max(axis=2) > 2


def set_sliders(app, values: dict) -> None:
    """Set several sliders as one state (one draw), as the benchmark's student would reach it step by step."""
    with app.quiet(*app.sliders.values()):
        for k, v in values.items():
            app.sliders[k].value = v
    app.draw()


# --------------------------------------------------------------------------------------------------
# the glyph cache
# --------------------------------------------------------------------------------------------------

TEXT = st.text(alphabet="abcdefghijklmnopqrstuvwxyz ABCXYZ0123456789=.,:;-+()°αβγ|'", min_size=1, max_size=40)


@settings(max_examples=40)
@given(TEXT, st.floats(5.0, 16.0), st.sampled_from([0.0, 90.0, 30.0, -12.5]), st.floats(10.0, 150.0),
       st.floats(10.0, 150.0), st.booleans(), st.sampled_from(["normal", "bold"]), st.integers(1, 9))
def test_glyph_cache_draws_the_pixels_agg_draws(s, size, angle, x, y, antialiased, weight, shift):
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties

    prop = FontProperties(size=size, weight=weight)
    agg, cached = RendererAgg(320, 240, 144), RendererAgg(320, 240, 144)
    cached.draw_text = types.MethodType(glyphs._draw_text, cached)
    # the same string again, moved by whole pixels (drawn from the cache) and by a fraction (new bitmaps)
    for dx, dy in ((0.0, 0.0), (shift, 2 * shift), (0.37 * shift, 0.0), (0.0, 0.0)):
        for r in (agg, cached):
            gc = r.new_gc()
            gc.set_antialiased(antialiased)
            gc.set_foreground((0.1, 0.4, 0.8))
            r.draw_text(gc, x + dx, y + dy, s, prop, angle)
            gc.restore()
    a, b = np.asarray(agg.buffer_rgba()), np.asarray(cached.buffer_rgba())
    assert np.array_equal(a, b)


def test_cache_glyphs_draws_a_figure_as_agg_does_and_keeps_mathtext():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    def make():
        fig = ck.viz.figure.Figure(figsize=(4, 3), dpi=100)
        ax = fig.add_subplot()
        ax.plot([0, 1], [0, 1], label=r"$\|S - I\|_F$ per joint")
        ax.set(title="a title: 12.5 degrees", xlabel="x (m)", ylabel="rotated label")
        ax.legend()
        ax.text(0.2, 0.7, "shoulder\nelbow", rotation=20)
        return fig

    plain = FigureCanvasAgg(make())
    plain.draw()
    fast = FigureCanvasAgg(make())
    renderer = glyphs.cache_glyphs(fast)
    assert "draw_text" in vars(renderer)  # installed on this renderer only
    assert "draw_text" not in vars(plain.get_renderer())
    for _ in range(2):  # the second draw comes from the cache
        fast.draw()
        assert np.array_equal(np.asarray(plain.buffer_rgba()), np.asarray(fast.buffer_rgba()))


def test_glyph_cache_is_shared_safely_by_drawing_threads_and_survives_being_emptied(monkeypatch):
    """Apps draw on worker threads (each thread has its own fonts): every figure still comes out as Agg draws it."""
    import threading

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    def make(k):
        fig = ck.viz.figure.Figure(figsize=(3, 2), dpi=90)
        ax = fig.add_subplot()
        ax.set_title(f"frame {k}: alpha = {5 * k - 40} degrees")
        ax.text(0.1, 0.5, f"t = {0.37 * k:.2f} s")
        return fig

    def reference(k):
        c = FigureCanvasAgg(make(k))
        c.draw()
        return np.array(c.buffer_rgba())

    refs = [reference(k) for k in range(6)]
    monkeypatch.setattr(glyphs, "MAX_GLYPHS", 40)  # emptied again and again while the threads draw
    monkeypatch.setattr(glyphs, "MAX_LAYOUTS", 5)
    bad = []

    def work():
        for k in range(6):
            c = FigureCanvasAgg(make(k))
            glyphs.cache_glyphs(c)
            c.draw()
            if not np.array_equal(np.asarray(c.buffer_rgba()), refs[k]):
                bad.append(k)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60.0)  # a hang guard
    assert not any(t.is_alive() for t in threads) and bad == []


# --------------------------------------------------------------------------------------------------
# chapter 02b: the gimbal
# --------------------------------------------------------------------------------------------------

GIMBAL_STATES = [(20, 30, 40), (115, 55, 150), (0, 90, 0), (-175, -90, 60), (45, 180, -120), (5, -35, 175)]


def test_gimbal_frames_show_the_lesson_figure_of_the_same_angles():
    app = ck.viz.widgets.ch02b.gimbal_app()
    for deg in GIMBAL_STATES:
        set_sliders(app, dict(zip(("alpha", "beta", "gamma"), deg)))
        ref = figure_png(ck.viz.plot_gimbal(np.radians(deg)), dpi=int(app.dpi * app.scale))
        d = differing(app.png, ref)
        # a frame's artists go over the background, so where the |det| curve meets the spines at +-180
        # degrees the curve is on top: a few pixels there, none anywhere else
        assert d.sum() <= 16, f"{deg}: {d.sum()} pixels differ"
        if d.any():
            ys, xs = np.nonzero(d)
            w = pixels(ref).shape[1]
            assert set(np.round(xs / w, 2)) <= {0.56, 0.98}, f"{deg}: pixels differ away from the spines"
    assert app.live.full_draws == 1


def test_gimbal_sliders_over_their_whole_range_never_redraw_the_background():
    app = ck.viz.widgets.ch02b.gimbal_app()
    for slider in app.sliders.values():
        for v in range(slider.min, slider.max + 1, 45):
            slider.value = v
    assert app.live.frames == app.redraws.count and app.live.frames >= 25
    assert app.live.full_draws == 1 and app.errors == []


def test_gimbal_title_text_sits_exactly_where_the_title_would():
    """The panel's title is a text of its own over a transparent stand-in: it must land where the title lands."""
    fig = ck.viz.plot_gimbal(np.radians([115, 55, 150]))
    ax = fig.axes[0]
    shown = figure_png(fig, dpi=100)
    (text,) = [t for t in ax.get_children() if type(t).__name__ == "TitleText"]
    words = text.get_text()
    text.remove()
    ax.title.set_text(words)
    ax.title.set_alpha(None)
    fig.set_layout_engine("none")  # keep the layout the first draw made (the stand-in's room)
    assert np.array_equal(pixels(shown), pixels(figure_png(fig, dpi=100)))
    # and it does not run into the legend (the axes moves its title up past the legend)
    fig.canvas.draw()
    assert ax.title.get_window_extent().ymin >= ax.get_legend().get_window_extent().ymax - 1


@settings(max_examples=10)
@given(st.tuples(*[st.integers(-36, 36).map(lambda k: 5 * k)] * 3))
def test_nothing_a_state_draws_reaches_the_legend_drawn_once(deg):
    """The ring legend is in the cached background: a frame's artists would be drawn over it if they reached it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.transforms import Bbox

    fig = ck.viz.plot_gimbal(np.radians(deg))
    fig.set_dpi(40)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    boxes = [line.get_window_extent(canvas.get_renderer()) for line in ax.lines]
    for face in ax.collections:  # projected by the draw; a 3D collection reports no extent of its own
        xy = ax.transData.transform(np.concatenate([path.vertices for path in face.get_paths()]))
        boxes.append(Bbox([xy.min(axis=0), xy.max(axis=0)]))
    assert len(boxes) == 8  # three rings, three axles, two faces of the dart
    for box in boxes:
        assert not box.overlaps(legend), (deg, box, legend)


def test_dart_faces_are_stacked_as_mplot3d_stacks_them():
    """The z-orders draw_gimbal gives the dart's faces are the ones a full draw of the axes assigns."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for deg in GIMBAL_STATES:
        fig = ck.viz.plot_gimbal(np.radians(deg))
        faces = list(fig.axes[0].collections)
        ours = [f.get_zorder() for f in faces]
        FigureCanvasAgg(fig).draw()
        assert [f.get_zorder() for f in faces] == ours, deg
        assert min(ours) > max(line.get_zorder() for line in fig.axes[0].lines)  # the dart is over the rings


@settings(max_examples=60)
@given(st.lists(st.tuples(*[st.floats(-7.0, 7.0)] * 3), min_size=1, max_size=6))
def test_batched_gimbal_axes_are_the_closed_form(angles):
    a = np.array(angles)
    got = ck.viz.gimbal_axes(a)
    _, b, g = a.T
    outer = np.broadcast_to([0.0, 0.0, 1.0], a.shape)
    middle = np.stack([-np.sin(g), np.cos(g), 0 * g], axis=-1)  # R_z(gamma) e_y
    inner = np.stack([np.cos(g) * np.cos(b), np.sin(g) * np.cos(b), -np.sin(b)], axis=-1)  # R_z R_y e_x
    np.testing.assert_allclose(got, np.stack([outer, middle, inner], axis=-1), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(got), -np.cos(b), atol=1e-12)
    for k in range(len(a)):
        np.testing.assert_array_equal(got[k], ck.viz.gimbal_axes(a[k]))


@pytest.mark.parametrize("bad", [np.zeros((2, 4)), np.zeros(2), [[0.0, np.nan, 0.0]], np.full((50, 3), np.inf)])
def test_batched_gimbal_axes_refuse_bad_angles(bad):
    with pytest.raises(ShapeError, match="angles: expected"):
        ck.viz.gimbal_axes(bad)


def test_the_gimbal_figure_still_takes_one_set_of_angles():
    with pytest.raises(ShapeError, match="three finite Euler angles"):
        ck.viz.plot_gimbal(np.zeros((2, 3)))


# --------------------------------------------------------------------------------------------------
# chapter 03: combine
# --------------------------------------------------------------------------------------------------


def _combine_states(app, n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append({k: int(rng.integers(-36, 37) * 5) if "rot" in k else round(float(rng.integers(-12, 13) * 0.05), 2)
                    for k in app.sliders})
    return out


def test_combine_frames_are_combine_figure_pixel_for_pixel():
    app = ck.viz.widgets.ch03.combine_app()
    for i, state in enumerate(_combine_states(app, 5, seed=3)):
        if i == 3:
            app.mode.value = "add"
        set_sliders(app, state)
        ref = ck.viz.widgets.ch03.combine_figure(app.skeleton, app.delta(), app.mode.value, extent=app._extent)
        assert not differing(app.png, figure_png(ref, dpi=int(app.dpi * app.scale))).any(), state
    assert app.live.full_draws == 2  # the first frame, and the mode's new title


def test_combine_view_holds_for_every_slider_setting():
    """The app's extent bounds every joint of both modes, so no slider setting moves the limits."""
    app = ck.viz.widgets.ch03.combine_app()
    h, base = app.skeleton.hierarchy, app.skeleton.base_pose
    reach = app._extent.max()
    move = [k for k in app.sliders if not k.endswith("rot")]
    corners = [dict(zip(move, c)) for c in ((-0.6, -0.6), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6))]
    for i, state in enumerate(_combine_states(app, 300, seed=11)):
        state.update(corners[i % 4] if i % 2 else {})
        with app.quiet(*app.sliders.values()):
            for k, v in state.items():
                app.sliders[k].value = v
        d = app.delta()
        for mode in ("concatenate", "add"):
            p = ck.viz.joint_positions(h, ck.combine(base, d, mode))
            assert np.abs(p[:, :2]).max() <= reach + 1e-12
    full = app.live.full_draws
    for state in _combine_states(app, 6, seed=5):
        state.update(corners[0])
        set_sliders(app, state)
    assert app.live.full_draws == full
