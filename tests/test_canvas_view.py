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

import contextlib
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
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
    background = R.png_rgba(view.asset(view.last_background))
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
    assert asset["kind"] == "asset" and frame["kind"] == "frames" and frame["frames"][0]["background"] == asset["key"]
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
    assert kinds == ["asset", "asset", "frames", "frames", "frames"], kinds  # background, picture, 3 frames
    assert sent[0]["key"] == live.background_key and sent[2]["frames"][0]["background"] == sent[0]["key"]
    ax.set_title("new")  # the background changes: sent once more
    view.show(live, draw(0.5))
    assert [m["kind"] for m in sent[5:]] == ["asset", "frames"] and sent[5]["key"] == live.background_key
    sent.clear()
    view._on_page(view, {"kind": "need", "keys": [live.background_key]}, [])  # a reloaded page
    assert [m["kind"] for m in sent] == ["asset", "frames"]
    sent.clear()
    view._on_page(view, {"kind": "hello"}, [])
    assert [m["kind"] for m in sent] == ["frames"]
    view._on_page(view, "garbage", [])
    view._on_page(view, {"kind": "need", "keys": [3, None, "no such key"]}, [])
    assert [m["kind"] for m in sent] == ["frames", "frames"]


# --------------------------------------------------------------------- Play: frames sent ahead


def _playing_apps():
    from coursekit.viz.widgets import ch01, ch02, ch07

    return {
        "ch01 sprite player": lambda: ch01.sprite_player(background=False),
        "ch02 puppet": lambda: ch02.puppet_app(background=False),
        "ch02 gbot": lambda: ch02.gbot_app(background=False),
        "ch07 path": lambda: ch07.path_app(background=False),
    }


def _frames(message, kept: dict) -> dict:
    """The (header, buffers) of each frame of a "frames" message, by its tick, as the page reads it.

    ``kept`` maps the ids of the whole frames met so far to them (the page's ``byId``): a ``{"ref": id}``
    entry is the frame kept by that id, which must be there.
    """
    content, buffers = message
    assert content["kind"] == "frames"
    out, b = {}, 0
    for i, h in enumerate(content["frames"]):
        if "ref" in h:
            assert h["ref"] in kept, f"the kernel named frame {h['ref']}, which it never sent"
            out[content["tick"] + i] = kept[h["ref"]]
            continue
        frame = ({k: v for k, v in h.items() if k != "id"}, buffers[b:b + 3])
        b += 3
        kept[h["id"]] = out[content["tick"] + i] = frame
    assert b == len(buffers)
    return out


def _play_and_listen(app, view):
    sent = []
    view.send = lambda content, buffers=None: sent.append((content, buffers))
    view.recorded_kept = 0  # every frame recorded from the model, none reused: a wrong prediction shows
    view._recorded.clear()
    view._page_frames.clear()  # and sent whole: the listener here has none of the frames sent before
    app.play.playing = True
    return sent


def _predictions_hold(app, view, ticks: int) -> None:
    """Tick the Play ``ticks`` times, one at a time: each kernel frame is the one sent ahead for its tick."""
    sent = _play_and_listen(app, view)
    ahead: dict = {}
    kept: dict = {}
    for _ in range(ticks):
        app.player.tick()
        if not app.play.playing:
            break  # the path's end: Play stopped
        message = [m for m in sent if m[0]["kind"] == "frames"][-1]
        got = _frames(message, kept)
        tick = message[0]["tick"]
        # frames not recorded before: at most record_ahead of them a message (here none is kept)
        assert tick == app.player.value and len(got) == 1 + view.record_ahead
        if tick in ahead:
            assert ahead[tick] == got[tick], f"tick {tick}: the frame sent ahead is not the one the kernel drew"
        ahead.update({t: f for t, f in got.items() if t > tick})
    assert ahead


@pytest.mark.parametrize("name", list(_playing_apps()))
def test_while_playing_the_frames_sent_ahead_are_the_ones_the_ticks_bring(page, name):
    app = _playing_apps()[name]()
    if getattr(app, "scene", True) is None:
        pytest.skip("gBot's data is not available here")
    _predictions_hold(app, app.image, 9)


def test_the_paths_frames_ahead_stop_at_its_end(page):
    from coursekit.viz.widgets import ch07

    app = ch07.path_app(background=False)
    app.frame.value = app.frame.max - 2 * app.points_per_tick - 1
    sent = _play_and_listen(app, app.image)
    app.player.tick()
    got = _frames([m for m in sent if m[0]["kind"] == "frames"][-1], {})
    # 9 points from the end: its frame, one 8 points on, and the end, where the Play stops
    assert len(got) == 3 and app.frame.value == app.frame.max - 9
    app.player.tick(2)
    assert app.frame.value == app.frame.max and not app.play.playing


@settings(max_examples=12)  # each example makes an app and records ~30 frames (about 0.5 s)
@given(rate=st.sampled_from([-3.0, -1.25, -0.5, 0.25, 1.0, 2.75]), mode=st.sampled_from(["loop", "pingpong", "clamp"]),
       start=st.integers(0, 7), ticks=st.integers(1, 4))
def test_the_sprite_players_predictions_hold_at_any_rate_and_mode(rate, mode, start, ticks):
    """Hypothesis: whatever the rate, mode and keyframe, each tick's frame is the one sent ahead for it."""
    import os

    from coursekit.viz.widgets import ch01

    saved = os.environ.get("COURSEKIT_WIDGET_RENDERER")
    os.environ["COURSEKIT_WIDGET_RENDERER"] = "page"  # the fixture is function-scoped: set it per example
    try:
        app = ch01.sprite_player(background=False)
        app.mode.value, app.rate.value, app.frame.value = mode, rate, start
        app.player.tick(ticks)  # a jump of several ticks first, as a late Play sends them
        _predictions_hold(app, app.image, 4)
    finally:
        if saved is None:
            os.environ.pop("COURSEKIT_WIDGET_RENDERER")
        else:
            os.environ["COURSEKIT_WIDGET_RENDERER"] = saved


def test_frames_are_sent_ahead_only_while_playing_and_kept_by_their_state(page):
    """Not playing: one frame a message. Playing a loop twice: the second time nothing is recorded again
    and nothing is sent whole again (the page has every frame, named by id); a new view gets them whole."""
    from coursekit.viz.widgets import ch01

    app = ch01.sprite_player(background=False)
    sent = []
    app.image.send = lambda content, buffers=None: sent.append((content, buffers or []))
    app.player.tick()
    assert [len(m["frames"]) for m, _ in sent if m["kind"] == "frames"] == [1]
    kept: dict = {}
    _frames(sent[-1], kept)
    app.play.playing = True
    loop = round(app.controller.total_duration / app.player.dt)  # 16 ticks of 50 ms
    for _ in range(loop):
        app.player.tick()
        _frames(sent[-1], kept)
    recorded, before = app.image.recordings, len(sent)
    for _ in range(loop):
        app.player.tick()
        got = _frames(sent[-1], kept)
        assert len(got) == 1 + app.player.ahead
    assert app.image.recordings == recorded
    again = sent[before:]
    assert all(not buffers and all("ref" in h for h in m["frames"]) for m, buffers in again), \
        "a frame the page has was sent whole again"
    app.image._on_page(app.image, {"kind": "hello"}, [])  # a new view: the last message again, whole
    _frames(sent[-1], {})  # every frame whole, or named after it came whole in the same message (a loop's repeat)
    app.play.playing = False
    app.player.tick()
    assert len(sent[-1][0]["frames"]) == 1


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


@contextlib.contextmanager
def _lab_page(tmp_path_factory, name: str, cells: list[str], scale: int = 1):
    """A JupyterLab page (page mode) that ran a notebook of ``cells``: yields ``(page, root, errors, refused)``."""
    import nbformat
    from chromium import skip_reason

    if skip_reason():
        pytest.skip(skip_reason())
    import test_browser as tb

    root = tmp_path_factory.mktemp(f"{name}-lab")
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(c) for c in cells]
    nbformat.write(nb, root / f"{name}.ipynb")
    lab = tb.Lab(root, tmp_path_factory.mktemp(f"{name}-lab-home"))
    try:
        with tb.launched() as browser:
            context = browser.new_context(viewport={"width": 1280, "height": 800}, device_scale_factor=scale)
            refused = tb._refuse_other_ports(context, lab.port)
            page = context.new_page()
            page.set_default_timeout(120_000)
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" or "coursekit" in m.text else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            tb._open(page, lab, f"{name}.ipynb")
            tb._run_all(page)
            page.locator(".jp-OutputArea-output .ck-view").first.wait_for(state="visible")
            yield page, root, errors, refused
            context.close()
    finally:
        lab.stop()


def _run_cell(page, k: int, starts: str) -> str:
    """Run the notebook's code cell ``k`` again; its output's text, once it starts with ``starts``."""
    cell = page.locator(".jp-Notebook .jp-CodeCell").nth(k)
    cell.locator(".jp-InputArea-editor").click()
    page.keyboard.press("Shift+Enter")
    page.wait_for_function(f"[...document.querySelectorAll('.jp-CodeCell')][{k}]"
                           f".querySelector('.jp-OutputArea-output')?.innerText.startsWith({starts!r})")
    return cell.locator(".jp-OutputArea-output").inner_text()


@pytest.mark.browser
def test_in_the_lab_a_slider_step_draws_the_canvas_like_the_agg_still(tmp_path_factory):
    """A live lab (page mode): a slider step draws an ops frame on the canvas that looks like Agg's still."""
    import base64
    import io

    from PIL import Image

    cells = ["import coursekit as ck\napp = ck.viz.widgets.ch07.ik_app()\napp",
             # the still the kernel holds, once the figure rests (the view's value, see App.show_live)
             "import time\ntime.sleep(2 * app.still_delay + 0.5)\napp.wait()\n"
             "_ = open('still.png', 'wb').write(app.image.value)\n"
             "print(type(app.image).__name__, app.image.fallbacks, app.image.frames)"]
    with _lab_page(tmp_path_factory, "canvas", cells, scale=2) as (page, root, errors, refused):
        view = page.locator(".jp-OutputArea-output .ck-view").first
        page.wait_for_function("document.querySelector('.ck-view').getAttribute('data-ck-frame') >= '1'")
        before = int(view.get_attribute("data-ck-frame"))
        handle = page.locator(".widget-slider .noUi-handle").first
        handle.scroll_into_view_if_needed()
        handle.focus()
        handle.press("ArrowRight")
        page.wait_for_function(f"+document.querySelector('.ck-view').getAttribute('data-ck-frame') > {before}",
                               polling="raf")
        # the kernel's still of the same state: run the second cell again
        (root / "still.png").unlink()
        out = _run_cell(page, 1, "CanvasView").split()
        assert out[:2] == ["CanvasView", "0"], f"fell back to PNG frames: {out}"
        url = page.evaluate("document.querySelector('.ck-view canvas').toDataURL('image/png')")
        css = page.evaluate("(() => { const c = document.querySelector('.ck-view canvas');"
                            " return [c.width, c.getBoundingClientRect().width]; })()")
        assert int(view.get_attribute("data-ck-frame")) > before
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
    assert not errors, f"console errors (or warnings of coursekit's): {errors[:5]}"
    assert not refused, f"the page asked for other ports: {refused[:3]}"


def test_at_rest_the_first_play_ticks_frames_are_sent_ahead(page):
    """Once the figure rests, the first ticks' frames go to the page: Play starts without waiting for them."""
    from coursekit.viz.widgets import ch01

    app = ch01.sprite_player(background=False)
    sent = []
    app.image.send = lambda content, buffers=None: sent.append((content, buffers or []))
    app.frame.value = 3
    kept: dict = {}
    _frames(sent[-1], kept)
    assert len(sent[-1][0]["frames"]) == 1  # a step: its own frame
    app._draw_live_stills()  # what the drawer thread does once nothing has moved for still_delay
    message = [m for m in sent if m[0]["kind"] == "frames"][-1]
    got = _frames(message, kept)
    assert message[0]["tick"] == app.player.value and len(got) == 1 + app.image.record_ahead
    app.play.playing = True
    before = app.image.recordings
    app.player.tick()  # the first tick's frame was among them: not recorded again
    assert app.image.recordings == before + app.image.record_ahead  # only frames further on are new


@pytest.mark.browser
def test_in_the_lab_play_draws_the_frames_sent_ahead_and_the_kernel_ends_where_the_page_stopped(tmp_path_factory):
    """A live lab: the puppet's Play (a PagePlay, its clock in the page) plays on from the frames the kernel
    sent ahead while the kernel is busy with a cell; on pause the kernel's model is at the page's last tick."""
    cells = ["import coursekit as ck\napp = ck.viz.widgets.ch02.puppet_app()\napp",
             # run again, the kernel is busy: no frame can come while it sleeps (run all at the start does not sleep)
             "import time\ntime.sleep(6 if globals().get('_again') else 0)\n_again = True",
             "app.wait()\nc = app.rig.skeleton_controller\n_runs = globals().get('_runs', 0) + 1\n"
             "print(_runs, type(app.play).__name__, app.play.value, app.player.ticks, "
             "round(c.time, 6), round(app.player.ticks * app.player.dt % c.total_duration, 6))"]
    with _lab_page(tmp_path_factory, "play", cells) as (page, root, errors, refused):
        # at rest, the first ticks' frames come ahead (the view then holds its own and record_ahead more)
        page.wait_for_function("document.querySelector('.ck-view').ckStats.held >= 5", polling=200)
        stats = page.evaluate("document.querySelector('.ck-view').ckStats")
        cell = page.locator(".jp-Notebook .jp-CodeCell").nth(1)
        cell.locator(".jp-InputArea-editor").click()
        page.keyboard.press("Shift+Enter")  # the sleep
        page.locator(".widget-play button").first.click()
        # six ticks of the page's clock: the first four have frames held, the kernel sends none meanwhile
        page.wait_for_function(f"document.querySelector('.ck-view').ckStats.ticks >= {stats['ticks'] + 6}",
                               polling=50)
        during = page.evaluate("document.querySelector('.ck-view').ckStats")
        page.locator(".widget-play button").nth(1).click()  # pause
        # frames drawn and no message came: they were the ones sent ahead (each tick of the four is
        # drawn unless the page stalled past it)
        assert during["messages"] == stats["messages"] and during["drawn"] > stats["drawn"], (stats, during)
        # the page sends the pause (and its last tick) once the kernel is idle again, after the sleep
        for run in range(2, 60):
            _, name, value, ticks, time, expected = _run_cell(page, 2, f"{run} PagePlay").split()
            if int(value):
                break
            page.wait_for_timeout(500)
        # the model played exactly the ticks of 50 ms the page's clock counted
        assert int(value) == int(ticks) >= 4 and float(time) == pytest.approx(float(expected), abs=1e-6)
        assert not errors, errors
        assert not refused, f"the page asked for other ports: {refused[:3]}"
