"""Fast frames for chapters 01 and 02's apps: AffineImage, CachedPixels and the apps on LiveFigure.

Each fast piece is checked against an independent computation (numpy's own nearest sampling at pixel
centres, matplotlib's imshow and legend drawn the ordinary way, the shoelace area of a polygon, the
per-bone Node2D matrices); the apps against the static figure functions that share their drawing
code, and for how often they redraw their background while a slider sweeps its range.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.viz.affine_image import AffineImage, draw_affine_image
from coursekit.viz.cached_pixels import CachedPixels
from coursekit.viz.figure import Figure, figure_png


def _canvas(figsize=(3.0, 2.0), dpi=100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=figsize)
    fig.set_dpi(dpi)
    return fig, FigureCanvasAgg(fig)


def _pixels(canvas) -> np.ndarray:
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).astype(int)


def _decode(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA")).astype(int)


# --------------------------------------------------------------------------------------------------
# AffineImage
# --------------------------------------------------------------------------------------------------


@settings(max_examples=12, deadline=None)
@given(angle=st.floats(-np.pi, np.pi), sx=st.floats(0.4, 2.5), sy=st.floats(0.4, 2.5), shear=st.floats(-0.6, 0.6),
       tx=st.floats(-3, 3), ty=st.floats(-3, 3), seed=st.integers(0, 2**16))
def test_affine_image_is_nearest_sampling_at_pixel_centres(angle, sx, sy, shear, tx, ty, seed):
    from matplotlib.transforms import Affine2D

    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (7, 5, 4), dtype=np.uint8)
    img[..., 3] = 255
    fig, canvas = _canvas()
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    ax.set(xlim=(-8, 8), ylim=(-6, 6))
    c, s = np.cos(angle), np.sin(angle)
    M = np.array([[c, -s, tx], [s, c, ty], [0, 0, 1]]) @ np.array([[sx, shear, 0], [0, sy, 0], [0, 0, 1]])
    draw_affine_image(ax, img, extent=(-2.5, 2.5, -3.5, 3.5), transform=Affine2D(M) + ax.transData)
    got = _pixels(canvas)
    # the independent computation: every pixel centre mapped back onto the image's texel grid
    H, W = got.shape[:2]
    X, Y = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    D = (Affine2D(M) + ax.transData).get_matrix()
    P = np.array([[1.0, 0, -2.5], [0, -1.0, 3.5], [0, 0, 1]])  # texel (col, row from top) -> extent
    inv = np.linalg.inv(D @ P)
    col = inv[0, 0] * X + inv[0, 1] * (H - Y) + inv[0, 2]
    row = inv[1, 0] * X + inv[1, 1] * (H - Y) + inv[1, 2]
    inside = (col >= 0) & (col < 5) & (row >= 0) & (row < 7)
    want = np.where(inside[..., None], img[np.clip(row, 0, 6).astype(int), np.clip(col, 0, 4).astype(int)], 255)
    # a pixel centre on a texel edge is a tie either way, and Pillow walks a row by adding the inverse
    # map's column pixel after pixel (its rounding error grows along the row): pixels within 0.01 texel
    # of an edge are left out
    tie = (np.abs(col - np.round(col)) < 1e-2) | (np.abs(row - np.round(row)) < 1e-2)
    assert np.array_equal(got[~tie][:, :3], want[~tie][:, :3])


def test_affine_image_looks_like_imshow():
    """Bilinear and nearest through a rotation against matplotlib's own resampling: the same picture."""
    from matplotlib.transforms import Affine2D

    rng = np.random.default_rng(3)
    img = np.repeat(np.repeat(rng.integers(0, 256, (6, 8, 4), dtype=np.uint8), 4, axis=0), 4, axis=1)
    img[..., 3] = 255
    M = np.array([[0.8, -0.5, 2.0], [0.4, 0.9, 1.0], [0, 0, 1]])
    out = {}
    for fast in (False, True):
        for interp in ("nearest", "bilinear"):
            fig, canvas = _canvas()
            ax = fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            tr = Affine2D(M) + ax.transData
            if fast:
                im = draw_affine_image(ax, img, extent=(0, 32, 24, 0), transform=tr, interpolation=interp)
                assert isinstance(im, AffineImage) and im in ax.images
            else:
                ax.imshow(img, extent=(0, 32, 24, 0), interpolation=interp, aspect="auto").set_transform(tr)
            ax.set(xlim=(-20, 40), ylim=(-5, 40))
            out[fast, interp] = _pixels(canvas)
    for interp in ("nearest", "bilinear"):
        d = np.abs(out[True, interp] - out[False, interp]).max(axis=-1)
        # texel edges may land on the neighbouring pixel (matplotlib snaps to 1/256 pixel): few and isolated
        assert d.mean() < 3.0 and np.percentile(d, 95) < 40, (interp, d.mean())


def test_affine_image_leaves_what_it_does_not_cover_to_axesimage():
    fig, canvas = _canvas()
    ax = fig.add_axes((0, 0, 1, 1))
    data = np.arange(12.0).reshape(3, 4)  # colormapped: AxesImage's own path
    im = draw_affine_image(ax, data, extent=(0, 4, 0, 3))
    im.set_clim(0, 11)
    ax.set(xlim=(0, 4), ylim=(0, 3))
    fast = _pixels(canvas)
    fig2, canvas2 = _canvas()
    ax2 = fig2.add_axes((0, 0, 1, 1))
    ax2.imshow(data, extent=(0, 4, 0, 3), interpolation="nearest", aspect="auto", vmin=0, vmax=11)
    ax2.set(xlim=(0, 4), ylim=(0, 3))
    assert np.array_equal(fast, _pixels(canvas2))
    # an image wholly outside the axes, or squashed flat, draws nothing and does not fail
    fig3, canvas3 = _canvas()
    ax3 = fig3.add_axes((0, 0, 1, 1))
    ax3.set(xlim=(0, 1), ylim=(0, 1))
    ax3.set_axis_off()
    rgba = np.full((2, 2, 4), 200, np.uint8)
    draw_affine_image(ax3, rgba, extent=(5, 6, 5, 6))
    from matplotlib.transforms import Affine2D

    draw_affine_image(ax3, rgba, transform=Affine2D(np.array([[1, 0, 0], [0, 0, 0], [0, 0, 1.0]])) + ax3.transData)
    assert (_pixels(canvas3)[..., :3] == 255).all()


# --------------------------------------------------------------------------------------------------
# CachedPixels
# --------------------------------------------------------------------------------------------------


def _legend_over_a_line(cached: bool):
    fig, canvas = _canvas((4, 3))
    ax = fig.subplots()
    ax.set(xlim=(0, 4), ylim=(-1, 1))
    ax.plot([0, 4], [-1, 1], label="curve")
    ax.plot([0, 4], [1, -1], "--", label="other")
    leg = ax.legend(loc="upper right", framealpha=0.8)
    if cached:
        ax.add_artist(CachedPixels(leg))
    ax.axvline(3.7, color="k", lw=3)  # under the legend (zorder 2 < 5)
    return fig, canvas


def test_cached_pixels_are_the_artist_drawn_there():
    want = _pixels(_legend_over_a_line(False)[1])
    fig, canvas = _legend_over_a_line(True)
    first, again = _pixels(canvas), _pixels(canvas)  # rasterized, then copied from the cache
    assert np.abs(first - want).max() <= 2  # Porter-Duff "over" is associative, up to rounding
    assert np.array_equal(first, again)
    svgs = []
    for f in (fig, _legend_over_a_line(False)[0]):  # not Agg: the legend itself is drawn, as vectors
        buf = io.BytesIO()
        f.savefig(buf, format="svg")
        svgs.append(buf.getvalue())
    assert svgs[0].count(b'id="legend_1"') == 1 and len(svgs[0]) == len(svgs[1])


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.floats(0.5, 11.5), st.floats(0.5, 7.5)), min_size=3, max_size=3))
def test_polygon_coverage_adds_up_to_its_area(points):
    from coursekit.viz.sprites import _coverage

    p = np.array(points)
    area = 0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))
    perimeter = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).sum()
    cov = _coverage(p, 12, 8)
    assert cov.shape == (8, 12) and cov.min() >= 0 and cov.max() <= 1
    # a sample is counted by its centre: the error is within a sample's width along the outline
    assert abs(cov.sum() - area) <= perimeter / 3 + 0.1
    assert np.allclose(_coverage(np.array([[1, 1], [3, 1], [3, 2], [1, 2]]), 4, 3),
                       [[0, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 0]])


# --------------------------------------------------------------------------------------------------
# the Godot reader's shortcuts (batched Node2D matrices, one S for every part)
# --------------------------------------------------------------------------------------------------


def test_godot_pose_is_the_per_bone_node2d_matrices(shared_data):
    from coursekit.io.godot import _trs2d

    scene, _, _ = ck.data.load_gbot()
    saved = np.array([_trs2d(b.position, b.rotation, b.scale) for b in scene.bones])
    np.testing.assert_array_equal(scene.pose_local(None), saved)
    for anim in (None, "walk", "run"):
        L = scene.pose_local(anim, 0.37)
        # the pose's channels back from each matrix: translation, angle, and the columns' lengths
        for j in range(len(scene.bones)):
            tx, ty = L[j, :2, 3]
            ang = np.arctan2(L[j, 1, 0], L[j, 0, 0])
            sx, sy = np.linalg.norm(L[j, :2, 0]), np.linalg.norm(L[j, :2, 1])
            np.testing.assert_allclose(_trs2d([tx, ty], ang, [sx, sy]), L[j], atol=1e-9)
        S = scene.skin_matrices(anim, 0.37)
        for part in scene.parts:
            np.testing.assert_array_equal(scene.part_vertices(part.name, anim, 0.37),
                                          scene.part_vertices(part.name, S=S))


# --------------------------------------------------------------------------------------------------
# the apps: one background, the static figure's pixels, Play at 20 frames a second
# --------------------------------------------------------------------------------------------------


def _same_picture(a: np.ndarray, b: np.ndarray, tolerance: float = 0.01) -> None:
    assert a.shape == b.shape
    d = np.abs(a - b).max(axis=-1)
    assert (d > 32).mean() < tolerance, (d > 32).mean()


def test_sprite_player_draws_frames_over_one_background():
    from coursekit.viz.widgets.ch01 import sprite_player_figure

    app = ck.viz.widgets.ch01.sprite_player(background=False)
    assert app.player.interval <= 66 and app.play.interval == app.player.interval
    live = app.live
    for k in [*range(len(app.frames)), 3, 0]:
        app.frame.value = k
    t0 = app.controller.time
    app.player.tick(5)  # five ticks of the interval each: animation time is ticks * interval, whatever the interval
    assert app.controller.time == pytest.approx(t0 + 5 * app.interval / 1000)
    assert app.live is live and live.full_draws == 1 and live.frames >= 10
    c = app.controller
    want = _decode(figure_png(sprite_player_figure(app.asset, app.frames, c, "bottom-left"), dpi=app.dpi * app.scale))
    _same_picture(_decode(app.image.value), want)
    app.origin.value = "top-left"  # the sheet's axes flip: a new background, once
    assert app.live is not live and app.live.full_draws == 1
    want = _decode(figure_png(sprite_player_figure(app.asset, app.frames, app.controller, "top-left"),
                              dpi=app.dpi * app.scale))
    _same_picture(_decode(app.image.value), want)


def test_puppet_app_draws_frames_over_one_background():
    from coursekit.viz.widgets.ch02 import _snapshot, puppet_figure

    app = ck.viz.widgets.ch02.puppet_app(background=False)
    assert app.player.interval <= 66
    live = app.live
    for t in np.linspace(0, app.time.max, 12):
        app.time.value = float(t)
    t0 = app.rig.skeleton_controller.time
    app.player.tick(3)  # three ticks of the interval each, as the Play sends them
    assert app.rig.skeleton_controller.time == pytest.approx((t0 + 3 * app.interval / 1000)
                                                             % app.rig.skeleton_controller.total_duration)
    assert app.live is live and live.full_draws == 1
    _same_picture(_decode(app.image.value), _decode(figure_png(puppet_figure(_snapshot(app.rig)), dpi=app.dpi * app.scale)))
    app.interpolation.value = "step"  # another curve is drawn thick: a new background
    assert app.live is not live and app.live.full_draws == 1
    _same_picture(_decode(app.image.value), _decode(figure_png(puppet_figure(_snapshot(app.rig)), dpi=app.dpi * app.scale)))


def test_gbot_app_keeps_one_view_for_an_animation(shared_data):
    from coursekit.viz.sprites import gbot_pose

    app = ck.viz.widgets.ch02.gbot_app(background=False)
    assert app.player.interval <= 66
    (ax,) = app.live.fig.axes
    for t in np.linspace(0, app.time.max, 15):
        app.time.value = float(t)
        pts = np.vstack(gbot_pose(app.scene, app.animation.value, float(t))[0])
        (x0, x1), (y1, y0) = ax.get_xlim(), ax.get_ylim()  # y down
        assert (pts[:, 0] >= x0).all() and (pts[:, 0] <= x1).all() and (pts[:, 1] >= y0).all() and (pts[:, 1] <= y1).all()
    app.player.tick(4)
    assert app.live.full_draws == 1 and len(ax.images) == sum(len(p.polygons) for p in app.scene.parts)
    app.animation.value = "run"  # another animation's box: one more background
    app.time.value = 0.2
    assert app.live.full_draws == 2
