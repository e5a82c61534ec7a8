"""The widgets' fast redraw: a LiveFigure frame looks like a figure drawn from scratch, and the fast PNG writer
round-trips through Pillow's decoder (an independent reader)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from coursekit.errors import ShapeError
from coursekit.viz.figure import Figure, figure_png, image_png, png_size, title_text
from coursekit.viz.widgets.live import LiveFigure


def pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.sampled_from([3, 4]), st.integers(0, 2**32 - 1),
       st.sampled_from([0, 1, 6, 9]))
def test_image_png_round_trips_through_pillow(h, w, channels, seed, level):
    frame = np.random.default_rng(seed).integers(0, 256, size=(h, w, channels), dtype=np.uint8)
    png = image_png(frame, compress_level=level)
    assert png_size(png) == (w, h)
    back = Image.open(io.BytesIO(png))
    assert back.mode == ("RGBA" if channels == 4 else "RGB")
    assert np.array_equal(np.asarray(back), frame)


@pytest.mark.parametrize("bad", [np.zeros((4, 4, 2), np.uint8), np.zeros((4, 4, 4)), np.zeros((0, 4, 4), np.uint8)])
def test_image_png_refuses_what_is_not_an_rgba_frame(bad):
    with pytest.raises(ShapeError, match="image_png"):
        image_png(bad)


def _canvas():
    fig = Figure(figsize=(3.0, 2.0), layout="constrained")
    ax = fig.add_subplot()
    ax.set(xlim=(0, 10), ylim=(-1.5, 1.5), title="a title", xlabel="x")
    ax.grid(True)
    return fig, ax


def _curve(ax, phase):
    x = np.linspace(0, 10, 200)
    ax.plot(x, np.sin(x + phase), color="tab:blue")
    ax.text(1, 1.2, f"phase {phase:.1f}")


def test_a_frame_looks_like_the_same_figure_drawn_from_scratch():
    fig, ax = _canvas()
    live = LiveFigure(fig, dpi=80)
    for phase in (0.0, 1.0, 2.5):
        png = live.frame(lambda phase=phase: _curve(ax, phase))
        ref_fig, ref_ax = _canvas()
        _curve(ref_ax, phase)
        ref_fig.set_dpi(80)
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = FigureCanvasAgg(ref_fig)
        canvas.draw()
        ref = np.asarray(canvas.buffer_rgba())[..., :3].astype(int)
        got = pixels(png)
        assert got.shape == ref.shape
        # The same artists over the same background. The one known difference: a frame's artists go
        # over the background, so where the curve meets the left spine (z-order 2.5, above lines at 2
        # in a full draw) the curve is on top; a handful of pixels, nowhere else.
        differ = np.abs(got - ref).max(axis=2) > 2
        assert differ.sum() <= 0.001 * differ.size, f"phase {phase}: {differ.sum()} pixels differ"
    assert live.full_draws == 1 and live.frames == 3  # the background was drawn once
    assert len(ax.lines) == 1 and len(ax.texts) == 1  # last frame's artists only: earlier ones were removed


def test_a_frame_that_changes_the_background_redraws_it():
    fig, ax = _canvas()
    live = LiveFigure(fig, dpi=60)
    live.frame(lambda: _curve(ax, 0.0))
    a = pixels(live.frame(lambda: (_curve(ax, 0.0), ax.set_title("another title"))))
    assert live.full_draws == 2
    b = pixels(live.frame(lambda: (_curve(ax, 0.0), ax.set_xlim(0, 20))))
    assert live.full_draws == 3
    assert not np.array_equal(a, b)
    live.frame(lambda: _curve(ax, 0.0))
    assert live.full_draws == 3  # unchanged background: no full draw


@pytest.mark.parametrize("top", [None, "ticks"])
@pytest.mark.parametrize("kwargs", [{}, {"fontsize": 9}, {"fontsize": 12, "color": "tab:red"}])
def test_title_text_draws_what_set_title_draws(top, kwargs):
    """A title written as an artist of its own looks exactly like the axes' title, where the axes moves
    its title up past tick labels on top too; and a frame can change it without a full redraw."""
    images = []
    for ours in (False, True):
        fig = Figure(figsize=(3.0, 2.2))
        ax = fig.add_subplot()
        fig.subplots_adjust(top=0.75)
        if top:
            ax.xaxis.tick_top()
        if ours:
            if top:  # the axes moves only a title with text: a transparent stand-in gets it moved
                ax.set_title("frame 3: offset (0.75, 0.5)", alpha=0.0, **kwargs)
            title_text(ax, "frame 3: offset (0.75, 0.5)", **kwargs)
        else:
            ax.set_title("frame 3: offset (0.75, 0.5)", **kwargs)
        images.append(pixels(figure_png(fig, dpi=80)))
    assert np.array_equal(images[0], images[1])
    fig, ax = _canvas()
    live = LiveFigure(fig, dpi=50)
    for k in range(3):
        live.frame(lambda k=k: (_curve(ax, 0.0), title_text(ax, f"step {k}")))
    assert live.full_draws == 1


def test_a_background_comes_back_from_the_kept_ones_and_the_oldest_goes():
    fig, ax = _canvas()
    live = LiveFigure(fig, dpi=40)
    live.capacity = 2
    pngs = {}
    for x in (10, 20, 30, 20, 10):  # 30 pushes 10 out; 20 comes back from the kept ones, 10 is drawn again
        pngs.setdefault(x, []).append(pixels(live.frame(lambda x=x: (_curve(ax, 0.0), ax.set_xlim(0, x)))))
    assert live.full_draws == 4 and live.restored == 1
    for x, images in pngs.items():  # a restored background shows what a drawn one showed
        assert all(np.array_equal(images[0], im) for im in images), x


def test_a_frame_that_changes_the_ticks_or_their_labels_redraws_the_background():
    """The signature reads ticks from their locator and formatter (not from formatted labels): every
    change that shows is still seen, and a frame that sets the same ticks again costs no redraw."""
    from matplotlib.ticker import MaxNLocator

    fig, ax = _canvas()
    live = LiveFigure(fig, dpi=40)
    draws = []
    for change in (lambda: None,
                   lambda: ax.set_xticks([0, 5, 10]),                        # fixed ticks: redrawn
                   lambda: ax.set_xticks([0, 5, 10]),                        # the same again: not
                   lambda: ax.set_xticks([0, 2, 10]),                        # other values: redrawn
                   lambda: ax.set_xticklabels(["a", "b", "c"]),              # labels: redrawn
                   lambda: ax.set_xticklabels(["a", "b", "c"]),              # the same labels: not
                   lambda: ax.yaxis.set_major_locator(MaxNLocator(3)),       # a locator: redrawn
                   lambda: ax.yaxis.set_major_locator(MaxNLocator(3)),       # a new one, the same settings: not
                   lambda: ax.yaxis.set_major_locator(MaxNLocator(5))):      # other settings: redrawn
        live.frame(lambda change=change: (_curve(ax, 0.0), change()))
        draws.append(live.full_draws + live.restored)
    assert np.diff(draws).tolist() == [1, 0, 1, 1, 0, 1, 0, 1]
