"""Chapter 07's apps redraw frame by frame (LiveFigure, a kept pyvista plotter) and still show the figures
drawn from scratch: pixel for pixel, with few full redraws over a slider's whole range."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import IKError
from coursekit.viz import ik as vik
from coursekit.viz.figure import Figure, figure_png
from coursekit.viz.widgets import ch07

pytest.importorskip("ipywidgets")
Image = pytest.importorskip("PIL.Image")


def _pixels(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _differ(png: bytes, fig) -> int:
    """Pixels where the app's PNG and ``fig`` drawn from scratch at the app's 160 dpi differ by more than 2 levels."""
    a, b = _pixels(png), _pixels(figure_png(fig, dpi=160))
    assert a.shape == b.shape
    return int((np.abs(a - b).max(axis=2) > 2).sum())


def _quiet_app(app):
    app.redraw = lambda: None  # widget changes draw only when the test calls draw()
    return app


# --------------------------------------------------------------------------------------------------
# the arm and its solvers
# --------------------------------------------------------------------------------------------------


def _ik_shown(app):
    chain = app.chain if app.use_limits.value else app.free
    return ch07.ik_figure(chain, [app.tx.value, app.ty.value], app.results, app.method.value)


def test_ik_app_frames_are_ik_figure_also_from_a_cached_background():
    app = _quiet_app(ch07.ik_app())
    # a few iterations; out of reach, runs of hundreds. Both targets clear of the spines and the
    # legend: a frame draws its marker over them, a figure drawn from scratch under them.
    near, far = (1.0, 1.2), (-1.5, 2.3)
    seen = [app.live.fig.axes[1].get_xlim()]
    for target in (near, far, near, far):
        app.tx.value, app.ty.value = target
        app.draw()
        assert _differ(app.image.value, _ik_shown(app)) == 0
        seen.append(app.live.fig.axes[1].get_xlim())
    assert seen[1] != seen[2]  # the iteration axis changed length ...
    assert app.live.full_draws == len(set(seen)) and app.live.restored == 2  # ... and came back from the cache


def test_ik_app_sweeping_a_slider_redraws_the_background_only_when_the_iteration_axis_changes():
    app = _quiet_app(ch07.ik_app())
    lengths = {app.live.fig.axes[1].get_xlim()}
    for x in np.arange(app.tx.min, app.tx.max, 0.08):
        app.tx.value = float(x)
        app.draw()
        lengths.add(app.live.fig.axes[1].get_xlim())
    live = app.live
    assert live.frames == 1 + len(np.arange(app.tx.min, app.tx.max, 0.08))
    assert live.full_draws == len(lengths) < live.frames // 5  # one per axis length, each drawn once
    app.tx.value = 1.0  # the target clear of the spine (a frame draws its marker over it)
    app.draw()
    assert _differ(app.image.value, _ik_shown(app)) == 0


def test_ik_app_limits_toggle_switches_figures_and_the_status_lists_every_run():
    app = _quiet_app(ch07.ik_app())
    with_limits = app.live
    app.use_limits.value = False
    app.draw()
    assert app.live is not with_limits  # the free arm's figure has no "joint limits" legend entry
    labels = [t.get_text() for t in app.live.fig.axes[0].get_legend().get_texts()]
    assert labels == ["target"]
    assert _differ(app.image.value, _ik_shown(app)) == 0
    for m, r in app.results.items():
        assert f"{m} {r.iterations}" in app.status.value


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 20000))
def test_iteration_axis_is_the_shortest_listed_length_that_holds_the_run(n):
    lo, hi = ch07._iteration_axis(n)
    top = hi / 1.25
    assert lo == -0.5 and top >= n
    shorter = [b for b in ch07.IK_ITERATION_AXES if b < top]
    assert all(b < n for b in shorter)  # no shorter listed length would do
    assert top in ch07.IK_ITERATION_AXES or top == n  # past the last listed length: the run itself


def test_ik_error_axis_holds_every_error_an_app_target_can_have():
    chain = ck.ik.PlanarChain([1.0, 0.8, 0.6])
    lo, hi = ch07.IK_ERROR_LIMITS
    # the largest error: an arm along +x and a target at the slider's far corner on the other side
    worst = float(np.linalg.norm(chain.end_effector(np.zeros(3)) - [-1.1 * chain.reach, -1.1 * chain.reach]))
    assert worst < hi and lo < ch07.IK_ERROR_FLOOR


def test_background_cache_keeps_the_most_recently_used_backgrounds():
    fig = Figure(figsize=(2, 1.5))
    ax = fig.add_subplot()
    live = ch07.BackgroundCache(fig, dpi=40)
    live.capacity = 2
    for x in (1, 2, 3, 2, 1):  # 3 pushes 1 out; 2 comes from the cache, 1 is drawn again
        live.frame(lambda x=x: ax.set_xlim(0, x))
    assert live.full_draws == 4 and live.restored == 1 and len(live._backgrounds) == 2


# --------------------------------------------------------------------------------------------------
# the figures' drawing helpers
# --------------------------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(0, 2**32 - 1), st.integers(1, 10))
def test_draw_poses_draws_every_pose_with_its_opacity(k, seed, levels):
    rng = np.random.default_rng(seed)
    chain = ck.ik.PlanarChain([1.0, 0.8, 0.6])
    angles = rng.uniform(-np.pi, np.pi, (k, 3))
    alpha = rng.uniform(0.05, 1.0, k)
    ax = Figure().subplots()
    links, *dots = vik.draw_poses(ax, chain, angles, color="C1", alpha=alpha, levels=levels)
    P = chain.joint_positions(angles)  # (k, 4, 2), checked against the chain's own forward kinematics
    np.testing.assert_allclose(np.array(links.get_segments()), P)
    np.testing.assert_allclose(links.get_colors()[:, 3], alpha)
    assert 1 <= len(dots) <= levels
    drawn = np.vstack([np.column_stack(d.get_data()) for d in dots])
    np.testing.assert_allclose(np.sort(drawn, axis=0), np.sort(P[:, :-1].reshape(-1, 2), axis=0))
    owners = 0
    for d in dots:  # a pose's joints are drawn at an opacity within one step of the pose's
        xy = np.column_stack(d.get_data())
        members = [alpha[i] for i in range(k) if np.any(np.all(np.isclose(P[i, 1], xy), axis=1))]
        owners += len(members)
        assert members and max(abs(m - d.get_alpha()) for m in members) <= 1.0 / levels + 1e-12
    assert owners == k


def test_plot_iterations_needs_a_recorded_result():
    chain = ck.ik.PlanarChain([1.0, 0.8])
    r = ck.ik.solve(chain, [1.0, 0.5])
    with pytest.raises(IKError, match="record=True"):
        vik.plot_iterations(chain, r, [1.0, 0.5], ax=Figure().subplots())


# --------------------------------------------------------------------------------------------------
# writing a word
# --------------------------------------------------------------------------------------------------


def test_path_app_plays_the_whole_word_over_one_background():
    app = _quiet_app(ch07.path_app(points=300))
    for k in range(1, app.points + 1, 23):
        app.frame.value = k
        app.draw()
    assert app.live.full_draws == 1  # the word, the axes and the legend: drawn once
    app.frame.value = 250
    app.draw()
    direct = ch07.path_figure(app.chain, app.path, app.trace, 249, app.pen_down)
    assert _differ(app.image.value, direct) == 0
    app.solver.value = "fabrik"  # its handler re-traces (the redraw is the test's)
    app.draw()  # another trace frames other poses: one more full draw
    assert app.live.full_draws == 2
    assert _differ(app.image.value, ch07.path_figure(app.chain, app.path, app.trace, 249, app.pen_down)) == 0
    app.solver.value = "dls"
    app.draw()  # back to the first solver: its background comes from the cache
    assert app.live.full_draws == 2 and app.live.restored == 1
    assert _differ(app.image.value, ch07.path_figure(app.chain, app.path, app.trace, 249, app.pen_down)) == 0


# --------------------------------------------------------------------------------------------------
# the skinned leg
# --------------------------------------------------------------------------------------------------


def test_tube_app_kept_plotter_renders_what_a_new_plotter_renders():
    if not ck.viz.render.available():
        pytest.skip("VTK cannot render off screen here")
    from coursekit.viz import render

    app = _quiet_app(ch07.tube_app())

    def fresh():
        pl = app._plotter()
        try:
            return pl.screenshot(return_img=True)
        finally:
            pl.close()

    # the last one bends the leg toward the camera, past the first frame's near clipping plane
    for target in ((1.0, 2.0, 0.5), (-2.0, 1.0, 1.5), (4.5, 4.5, 4.5)):
        for s, v in zip(app.sliders.values(), target):
            s.value = v
        app.draw()
        np.testing.assert_array_equal(_pixels(app.image.value), render.gl_call(fresh))
