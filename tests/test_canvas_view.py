"""The page-drawn 2D figures (coursekit.viz.widgets.canvas): recorded ops replay to the Agg frame.

Every converted app is made with ``COURSEKIT_WIDGET_RENDERER=page``, drawn in the caller (so that
its ``value`` is the Agg still of each frame), moved once, and its last ops frame replayed by
``tests/canvas_replay.py`` (Agg fills and strokes the recorded canvas-pixel paths; pictures are
resampled there with numpy) over the background the view sent. The replay is compared with the
still.

Tolerance: the two differ where rasterization differs, not where geometry does. Text is drawn from
unhinted outlines (Agg hints its glyphs), and a snapped rectangle's edge may land one pixel over
(snapping rounds after a different y flip). So a pixel counts as wrong only when no pixel of the
still within one pixel of it is within 64 levels (of 255) of it, and at most 0.3 % of the pixels
may be wrong (a missing or misplaced artist, a wrong colour, a picture drawn flipped or a pixel off
all cost far more: the sprite apps' smallest sprite is ~1 % of their figure), with a mean
difference of at most 2 levels.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))
import canvas_replay as R  # noqa: E402

WRONG = 64
AT_MOST_WRONG = 0.003
AT_MOST_MEAN = 2.0


@pytest.fixture
def page(monkeypatch):
    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")


def _apps():
    from coursekit.viz.widgets import ch01, ch02, ch02b, ch03, ch04, ch07, ch09

    def first(sliders):
        return list(sliders.values())[0]

    return {
        "ch01 sprite player": (lambda: ch01.sprite_player(background=False), "image", lambda a: setattr(a.frame, "value", 2)),
        "ch02 puppet": (lambda: ch02.puppet_app(background=False), "image",
                        lambda a: setattr(a.time, "value", a.time.max / 3)),
        "ch02 gbot": (lambda: ch02.gbot_app(background=False), "image", lambda a: setattr(a.time, "value", 0.3)),
        "ch02b gimbal": (lambda: ch02b.gimbal_app(background=False), "image",
                         lambda a: setattr(first(a.sliders), "value", 45)),
        "ch03 combine": (lambda: ch03.combine_app(background=False), "image",
                         lambda a: setattr(first(a.sliders), "value", 45)),
        "ch04 bind pose": (lambda: ch04.bind_pose_app(background=False), "image",
                           lambda a: setattr(first(a.sliders), "value", 45)),
        "ch07 ik": (lambda: ch07.ik_app(background=False), "image", lambda a: setattr(a.tx, "value", 0.3)),
        "ch07 path": (lambda: ch07.path_app(background=False), "image", lambda a: setattr(a.frame, "value", 300)),
        "ch09 sweep plot": (lambda: ch09.candy_wrapper_app(backend="matplotlib", background=False), "plot",
                            lambda a: setattr(a.angle, "value", 90.0)),
    }


def wrong_pixels(ops: np.ndarray, still: np.ndarray) -> np.ndarray:
    """``(h, w)`` bool: pixels of ``ops`` with no pixel of ``still`` within one pixel and ``WRONG`` levels of them."""
    h, w = still.shape[:2]
    padded = np.pad(still.astype(int), ((1, 1), (1, 1), (0, 0)), mode="edge")
    ok = np.zeros((h, w), bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            near = padded[dy:dy + h, dx:dx + w]
            ok |= np.abs(ops.astype(int) - near).max(axis=2) <= WRONG
    return ~ok


def _replayed(view):
    frame = view.last
    background = R.png_rgba(view.asset(view._last[0]["background"]))
    pictures = {k: R.png_rgba(view.asset(k)) for k in frame.pictures}
    return R.replay(frame, background, pictures, 1.0)


def _record_every_app(monkeypatch):
    """The apps that keep PNG frames in a live lab (``page_figures = False``) can be recorded all the same."""
    from coursekit.viz.widgets import ch03, ch04

    for cls in (ch03.CombineApp, ch04.BindPoseApp):
        monkeypatch.setattr(cls, "page_figures", True)


@pytest.mark.parametrize("name", list(_apps()))
def test_a_converted_apps_ops_replay_to_its_agg_frame(page, monkeypatch, name):
    from coursekit.viz.widgets.canvas import CanvasView

    _record_every_app(monkeypatch)
    make, attr, move = _apps()[name]
    app = make()
    view = getattr(app, attr)
    assert isinstance(view, CanvasView)
    move(app)
    assert view.last is not None and view.fallbacks == 0, f"{name}: the frame fell back to a PNG"
    ops, still = _replayed(view), R.png_rgba(view.value)
    assert ops.shape == still.shape
    wrong = wrong_pixels(ops, still)
    mean = np.abs(ops.astype(int) - still.astype(int)).mean()
    assert wrong.mean() <= AT_MOST_WRONG and mean <= AT_MOST_MEAN, \
        f"{name}: {wrong.mean():.3%} of the pixels differ, mean difference {mean:.2f}"


def test_the_tolerance_sees_a_missing_artist(page):
    """The check above fails when one frame artist is left out (so it can fail)."""
    from coursekit.viz.widgets.canvas import OP_PATH

    make, attr, move = _apps()["ch07 ik"]
    app = make()
    view = getattr(app, attr)
    move(app)
    frame = view.last
    widest = max((r for r in frame.table if r[0] == OP_PATH), key=lambda r: frame.styles[r[1]][2])
    frame.table = np.array([r for r in frame.table if r is not widest and not np.array_equal(r, widest)])
    assert wrong_pixels(_replayed(view), R.png_rgba(view.value)).mean() > AT_MOST_WRONG / 10


def test_an_app_can_keep_png_frames_in_a_live_lab(page):
    import ipywidgets as W

    from coursekit.viz.widgets import ch03, ch04, ch07

    for app in (ch03.combine_app(background=False), ch04.bind_pose_app(background=False)):
        assert type(app).page_figures is False and type(app.image) is W.Image
    from coursekit.viz.widgets.canvas import CanvasView

    assert isinstance(ch07.ik_app(background=False).image, CanvasView)  # the others draw in the page


def test_png_mode_keeps_the_plain_image(monkeypatch):
    import ipywidgets as W

    from coursekit.viz.widgets import ch04

    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "png")
    app = ch04.bind_pose_app(background=False)
    assert type(app.image) is W.Image and app.image.value[:4] == b"\x89PNG"


# --------------------------------------------------------------------- the recorder, on its own


def _figure(xlim, ylim, dpi=100.0):
    from coursekit.viz.figure import Figure
    from coursekit.viz.widgets.live import LiveFigure

    fig = Figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.set(xlim=xlim, ylim=ylim)
    return LiveFigure(fig, dpi=dpi), ax


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@given(points=st.lists(st.tuples(finite, finite), min_size=2, max_size=30),
       x0=st.floats(-50, 50), width=st.floats(0.5, 500), y0=st.floats(-50, 50), height=st.floats(0.5, 500),
       dpi=st.sampled_from([72.0, 100.0, 144.0, 160.0]))
def test_a_recorded_paths_vertices_are_the_display_transform_of_its_data(points, x0, width, y0, height, dpi):
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    from coursekit.viz.widgets.canvas import OP_PATH, record

    live, ax = _figure((x0, x0 + width), (y0, y0 + height), dpi)
    data = np.array(points, float)
    # no snapping (it rounds rectilinear paths to pixel centres on purpose), no simplification
    path = MplPath(data, [MplPath.MOVETO] + [MplPath.LINETO] * (len(data) - 1))
    frame = record(live, lambda: ax.add_patch(PathPatch(path, snap=False, facecolor="C0", clip_on=False)))
    (row,) = [r for r in frame.table if r[0] == OP_PATH]
    got = frame.vertices[row[3]:row[3] + row[4]].astype(float)
    display = ax.transData.transform(data)
    expected = np.column_stack([display[:, 0], live.canvas.get_renderer().height - display[:, 1]])
    assert got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-3 * (1 + np.abs(expected).max() / 1e3))
    assert frame.codes[row[3]] == 1 and (frame.codes[row[3] + 1:row[3] + row[4]] == 2).all()


def test_a_frame_the_recorder_cannot_draw_goes_as_the_agg_png(page):
    """Gouraud shading has no canvas op: the view sends Agg's frame instead and counts a fallback."""
    from coursekit.viz.widgets.canvas import CanvasView

    live, ax = _figure((0, 1), (0, 1))
    view = CanvasView()
    sent = []
    view.send = lambda content, buffers=None: sent.append((content, buffers))
    x, y = np.array([0.1, 0.9, 0.5]), np.array([0.1, 0.2, 0.9])
    assert view.show(live, lambda: ax.tripcolor(x, y, [0.0, 0.5, 1.0], shading="gouraud")) is False
    assert view.fallbacks == 1 and view.last is None
    (asset, png), (frame, _) = sent
    assert asset["kind"] == "asset" and frame["kind"] == "frame" and frame["background"] == asset["key"]
    assert np.array_equal(R.png_rgba(png[0]), R.png_rgba(live.frame(lambda: ax.tripcolor(x, y, [0.0, 0.5, 1.0],
                                                                                          shading="gouraud"))))
    # a hatch, too
    assert view.show(live, lambda: ax.bar([0.5], [0.5], hatch="//")) is False and view.fallbacks == 2


def test_the_view_sends_the_background_and_pictures_once_and_again_when_asked(page):
    from coursekit.viz.widgets.canvas import CanvasView

    live, ax = _figure((0, 1), (0, 1))
    picture = np.random.default_rng(0).integers(0, 255, (8, 6, 4), dtype=np.uint8)
    view = CanvasView()
    sent = []
    view.send = lambda content, buffers=None: sent.append(content)

    def draw(y):
        return lambda: (ax.plot([0, 1], [y, y]), ax.imshow(picture, extent=(0.2, 0.4, 0.2, 0.5)))

    for y in (0.2, 0.3, 0.4):
        assert view.show(live, draw(y))
    kinds = [m["kind"] for m in sent]
    assert kinds == ["asset", "asset", "frame", "frame", "frame"], kinds  # background, picture, 3 frames
    assert sent[0]["key"] == live.background_key and sent[2]["background"] == sent[0]["key"]
    ax.set_title("new")  # the background changes: sent once more
    view.show(live, draw(0.5))
    assert [m["kind"] for m in sent[5:]] == ["asset", "frame"] and sent[5]["key"] == live.background_key
    sent.clear()
    view._on_page(view, {"kind": "need", "keys": [live.background_key]}, [])  # a reloaded page
    assert [m["kind"] for m in sent] == ["asset", "frame"]
    sent.clear()
    view._on_page(view, {"kind": "hello"}, [])
    assert [m["kind"] for m in sent] == ["frame"]
    view._on_page(view, "garbage", [])
    view._on_page(view, {"kind": "need", "keys": [3, None, "no such key"]}, [])
    assert [m["kind"] for m in sent] == ["frame", "frame"]


def test_settle_calls_once_after_the_last_poke():
    import threading

    from coursekit.viz.widgets.base import Settle

    calls = []
    done = threading.Event()
    settle = Settle(lambda: (calls.append(1), done.set()), 0.05)
    for _ in range(20):
        settle.poke()
    assert done.wait(60)
    settle._thread and settle._thread.join(60)
    assert calls == [1]


def test_a_live_page_app_makes_its_still_only_once_it_rests(page):
    """In a live kernel the frames go as ops, and ``value`` (the Agg still) follows once nothing moves."""
    import threading

    from coursekit.viz.widgets import ch07

    app = ch07.ik_app(background=True)
    first = app.image.value
    assert first[:4] == b"\x89PNG"
    stills = []
    changed = threading.Event()
    app.image.observe(lambda c: (stills.append(c["new"]), changed.set()), names="value")
    for k in range(5):
        app.tx.value = 0.1 + 0.05 * k
        assert app.wait(60)
    assert changed.wait(60), "no still came after the frames stopped"
    assert app.wait(60)
    assert app.image.fallbacks == 0 and app.image.frames >= 1
    assert len(stills) <= 2  # one still for the rest (two if the machine paused mid-way), not one per frame
    # the still is the Agg frame of the state the last ops frame showed
    assert wrong_pixels(_replayed(app.image), R.png_rgba(stills[-1])).mean() <= AT_MOST_WRONG


# --------------------------------------------------------------------- in JupyterLab, in chromium


@pytest.mark.browser
def test_in_the_lab_a_slider_step_draws_the_canvas_like_the_agg_still(tmp_path_factory):
    """A live lab (page mode): a slider step draws an ops frame on the canvas that looks like Agg's still."""
    import base64
    import io

    import nbformat
    from chromium import skip_reason

    if skip_reason():
        pytest.skip(skip_reason())
    import test_browser as tb
    from PIL import Image

    root = tmp_path_factory.mktemp("canvas-lab")
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell("import coursekit as ck\napp = ck.viz.widgets.ch07.ik_app()\napp"),
                # the still the kernel holds, once the figure rests (the view's value, see App.show_live)
                nbformat.v4.new_code_cell("import time\ntime.sleep(2 * app.still_delay + 0.5)\napp.wait()\n"
                                          "_ = open('still.png', 'wb').write(app.image.value)\n"
                                          "print(type(app.image).__name__, app.image.fallbacks, app.image.frames)")]
    nbformat.write(nb, root / "canvas.ipynb")
    lab = tb.Lab(root, tmp_path_factory.mktemp("canvas-lab-home"))
    try:
        with tb.launched() as browser:
            context = browser.new_context(viewport={"width": 1280, "height": 800}, device_scale_factor=2)
            refused = tb._refuse_other_ports(context, lab.port)
            page = context.new_page()
            page.set_default_timeout(120_000)
            console: list[str] = []
            page.on("console", lambda m: console.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: console.append(str(e)))
            tb._open(page, lab, "canvas.ipynb")
            tb._run_all(page)
            view = page.locator(".jp-OutputArea-output .ck-view").first
            view.wait_for(state="visible")
            page.wait_for_function("document.querySelector('.ck-view').getAttribute('data-ck-frame') >= '1'")
            before = int(view.get_attribute("data-ck-frame"))
            handle = page.locator(".widget-slider .noUi-handle").first
            handle.scroll_into_view_if_needed()
            handle.focus()
            handle.press("ArrowRight")
            page.wait_for_function(f"+document.querySelector('.ck-view').getAttribute('data-ck-frame') > {before}",
                                   polling="raf")
            # the kernel's still of the same state: run the second cell again
            cell = page.locator(".jp-Notebook .jp-CodeCell").nth(1)
            (root / "still.png").unlink()
            cell.locator(".jp-InputArea-editor").click()
            page.keyboard.press("Shift+Enter")
            page.wait_for_function(
                "[...document.querySelectorAll('.jp-CodeCell')][1].querySelector('.jp-OutputArea-output')"
                "?.innerText.startsWith('CanvasView')")
            out = cell.locator(".jp-OutputArea-output").inner_text().split()
            assert out[:2] == ["CanvasView", "0"], f"fell back to PNG frames: {out}"
            url = page.evaluate("document.querySelector('.ck-view canvas').toDataURL('image/png')")
            css = page.evaluate("(() => { const c = document.querySelector('.ck-view canvas');"
                                " return [c.width, c.getBoundingClientRect().width]; })()")
            assert int(view.get_attribute("data-ck-frame")) > before
            context.close()
    finally:
        lab.stop()
    canvas = np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGBA"))
    still = R.png_rgba((root / "still.png").read_bytes())
    assert canvas.shape == still.shape
    assert css[1] <= css[0] / 2 + 0.5, f"the canvas is shown {css[1]} px wide, its natural width is {css[0] / 2}"
    # Chrome's rasterizer is not Agg's: an ops frame differs from the still somewhere (a still drawn on the
    # canvas would be identical)
    assert (canvas != still).any(), "the canvas shows the PNG still, not an ops frame"
    wrong = wrong_pixels(canvas, still)
    mean = np.abs(canvas.astype(int) - still.astype(int)).mean()
    print(f"canvas vs still: {wrong.mean():.4%} wrong, mean {mean:.3f}")
    assert wrong.mean() <= AT_MOST_WRONG and mean <= AT_MOST_MEAN, \
        f"the canvas differs from the still: {wrong.mean():.3%} of the pixels, mean {mean:.2f}"
    assert not console, f"console errors: {console[:5]}"
    assert not refused, f"the page asked for other ports: {refused[:3]}"
