"""Interactive apps of chapter 07: a 2D arm to solve, a word to write, a 3D leg that bends a mesh."""

from __future__ import annotations

import numpy as np

__all__ = ["ik_app", "path_app", "tube_app"]


def _show(out, draw):
    """Draw into an Output widget. Redraws never overlap: a request that arrives while one is being
    drawn (fast slider moves) is coalesced into one more redraw afterwards, with the latest values."""
    import threading

    import matplotlib.pyplot as plt
    from IPython.display import display

    state = _DRAW_STATE.setdefault(id(out), {"lock": threading.Lock(), "pending": None})
    state["pending"] = draw
    if not state["lock"].acquire(blocking=False):
        return
    try:
        while state["pending"] is not None:
            job, state["pending"] = state["pending"], None
            with out:
                out.clear_output(wait=True)
                fig = job()
                display(fig)
                plt.close(fig)
    finally:
        state["lock"].release()


_DRAW_STATE: dict = {}


def ik_app(lengths=(1.0, 0.8, 0.6), limits=((-1.2, 2.5), (0.0, 2.4), (-1.5, 1.5))):
    """A planar arm: set the target with the sliders, pick the solver; see the chain after each
    iteration (faded), the error per iteration of every solver on a log scale, and the joint limits
    (orange wedges). Returns the ipywidgets box."""
    import ipywidgets as W
    import matplotlib.pyplot as plt

    from .. import ik as vik
    from ...ik import METHODS, PlanarChain, solve

    chain = PlanarChain(lengths, limits=limits)
    R = chain.reach
    tx = W.FloatSlider(value=0.6 * R, min=-1.1 * R, max=1.1 * R, step=0.02, description="target x")
    ty = W.FloatSlider(value=0.4 * R, min=-1.1 * R, max=1.1 * R, step=0.02, description="target y")
    method = W.Dropdown(options=list(METHODS), value="dls", description="solver")
    use_limits = W.Checkbox(value=True, description="joint limits")
    status = W.HTML()
    out = W.Output()

    def redraw(*_):
        ch = chain if use_limits.value else PlanarChain(lengths)
        t = [tx.value, ty.value]
        res = {m: solve(ch, t, method=m, record=True) for m in METHODS}
        r = res[method.value]
        status.value = (f"<b>{method.value}</b>: converged={r.converged}, {r.iterations} iterations, "
                        f"error {r.error:.2e}<br>{r.reason}")

        def draw():
            fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
            vik.plot_iterations(ch, r, t, ax=ax[0], color=vik._COLORS[method.value])
            vik.plot_error_curves(res, ax=ax[1])
            fig.tight_layout()
            return fig

        _show(out, draw)

    for w in (tx, ty, method, use_limits):
        w.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox([tx, ty]), W.HBox([method, use_limits]), status, out])


def path_app(word="hello", lengths=(1.0, 0.8, 0.6), points=1210, method="dls"):
    """The end effector writes ``word``: a Play widget steps along the path; the arm is solved with warm
    starts for every point first (pick the solver to re-trace)."""
    import ipywidgets as W
    import matplotlib.pyplot as plt

    from .. import ik as vik
    from ...ik import METHODS, PlanarChain, trace_path, word_path

    chain = PlanarChain(lengths)
    path = word_path(word, points=points, origin=(-1.1, 0.9), size=0.5)
    state = {"trace": trace_path(chain, path, method=method)}
    # 1-based like the figure's title ("point 1 of 1210"); starts at the first point so Play writes the word
    play = W.Play(value=1, min=1, max=points, step=10, interval=60, description="play")
    frame = W.IntSlider(value=1, min=1, max=points, description="point")
    W.jslink((play, "value"), (frame, "value"))
    solver = W.Dropdown(options=list(METHODS), value=method, description="solver")
    info = W.HTML()
    out = W.Output()

    def retrace(*_):
        tr = trace_path(chain, path, method=solver.value)
        state["trace"] = tr
        info.value = (f"{solver.value}: all {points} points within 1e-6: {tr.all_converged}, worst error "
                      f"{tr.worst_error:.1e}, largest joint jump {tr.max_jump:.3f} rad, {1e3 * tr.seconds:.0f} ms")
        redraw()

    def redraw(*_):
        def draw():
            fig, ax = plt.subplots(figsize=(7, 4.5))
            vik.plot_path_trace(chain, path, state["trace"], frame=frame.value - 1, ax=ax)
            return fig

        _show(out, draw)

    frame.observe(redraw, names="value")
    solver.observe(retrace, names="value")
    retrace()
    return W.VBox([W.HBox([play, frame, solver]), info, out])


def tube_app(vtk: bool | None = None):
    """A 3D two-bone leg on chapter 06's skinned tube: move the target (and pick the pole) with sliders;
    the geometric IK poses the two bones and linear blend skinning deforms the mesh.

    Drawn with pyvista off screen where VTK renders here (one PNG per change), else with matplotlib 3D
    after a one-line notice. ``vtk=False`` forces matplotlib.
    """
    import threading

    import ipywidgets as W

    from .. import ik as vik
    from .. import render
    from ... import data

    sl = {k: W.FloatSlider(value=v, min=-4.5, max=4.5, step=0.1, description=k, continuous_update=False)
          for k, v in (("x", 2.0), ("y", 2.5), ("z", 0.5))}
    pole = W.Dropdown(options={"pole +y (elbow up)": (0.0, 1.0, 0.0), "pole -y (knee down)": (0.0, -1.0, 0.0),
                               "pole +z (toward you)": (0.0, 0.0, 1.0)},
                      value=(0.0, 1.0, 0.0), description="pole")
    info = W.HTML()
    asset = data.tube(bones=2)
    pv = render.pyvista() if vtk is not False else None
    target = lambda: [sl["x"].value, sl["y"].value, sl["z"].value]  # noqa: E731

    def status(r):
        info.value = (f"{'reached' if r.converged else 'out of reach'}: error {r.error:.1e}; "
                      f"shoulder {r.angles[0]:.3f} rad, elbow {r.angles[1]:.3f} rad")

    if pv is None:
        import matplotlib.pyplot as plt

        if vtk is not False:
            render.notice()
        out = W.Output()

        def redraw(*_):
            def draw():
                fig = plt.figure(figsize=(6, 5))
                ax = fig.add_subplot(projection="3d")
                vik.plot_skinned_tube(target(), pole.value, ax=ax, asset=asset)
                return fig

            status(vik.ik_skinned_tube(target(), pole.value, asset)[2])
            _show(out, draw)

        for w in (*sl.values(), pole):
            w.observe(redraw, names="value")
        redraw()
        return W.VBox([W.HBox(list(sl.values())), pole, info, out])

    _, V, r = vik.ik_skinned_tube(target(), pole.value, asset)
    F = asset.primitives[0].faces
    faces = np.hstack([np.full((len(F), 1), 3), F]).ravel()
    mesh = pv.PolyData(V.copy(), faces)
    bones = pv.lines_from_points(r.positions.copy())
    ball = pv.Sphere(radius=0.15)
    ball_rest = ball.points.copy()
    ball.points = ball_rest + np.asarray(target())

    def plotter(**kw):
        pl = pv.Plotter(window_size=(640, 480), **kw)
        pl.add_mesh(mesh, color="lightsteelblue", smooth_shading=True, opacity=0.85)
        pl.add_mesh(bones, color="black", line_width=5)
        pl.add_mesh(ball, color="crimson")
        pl.add_axes()
        pl.camera_position = [(0.5, 0.5, 16.0), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0)]
        return pl

    status(r)

    def update():
        _, V2, r2 = vik.ik_skinned_tube(target(), pole.value, asset)
        mesh.points = V2
        bones.points = r2.positions
        ball.points = ball_rest + np.asarray(target())
        status(r2)

    from IPython.display import display
    from PIL import Image

    out = W.Output()
    busy = threading.Lock()
    pending = [False]

    def redraw(*_):
        # One PNG per change from a fresh off-screen plotter, closed at once: no render window or trame
        # server outlives the draw (a live trame view here showed black or garbled frames after updates
        # in headless chromium, and once lost the kernel). Overlapping requests are coalesced.
        pending[0] = True
        if not busy.acquire(blocking=False):
            return
        try:
            while pending[0]:
                pending[0] = False
                update()
                pl = plotter(off_screen=True)
                try:
                    img = pl.screenshot(return_img=True)
                finally:
                    pl.close()
                with out:
                    out.clear_output(wait=True)
                    display(Image.fromarray(img))
        finally:
            busy.release()

    for w in (*sl.values(), pole):
        w.observe(redraw, names="value")
    redraw()
    return W.VBox([W.HBox(list(sl.values())), pole, info, out])
