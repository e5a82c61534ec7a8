"""The page-rendered 3D view (coursekit.viz.widgets.meshview): what the page receives skins as coursekit does.

The numpy replay below reads only the buffers a frontend receives (ipywidgets' binary buffers of the
widget's state, decoded from the wire format the module documents) and runs the vertex shader's math
(chapter 10's lbs.vert and dqs.vert, sign check included) on them; it never calls coursekit's skinning.
The browser test at the end draws the view in JupyterLab in headless chromium (WebGL2 on SwiftShader)
and compares its pixels with the pyvista still.
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import io
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.viz import render
from coursekit.viz.widgets import meshview as mv

# --------------------------------------------------------------------------- the wire, read independently


def _wire(view) -> dict:
    """The view's state as the frontend gets it: JSON values plus binary buffers, by trait name."""
    from ipywidgets.widgets.widget import _remove_buffers

    state, paths, buffers = _remove_buffers(view.get_state())
    for path, buf in zip(paths, buffers):
        state[path[0]] = bytes(buf)
    return state


def _replay(state: dict) -> np.ndarray:
    """Skinned positions ``(v, 3)`` from the wire alone, as the page's vertex shader computes them."""
    P = np.frombuffer(state["positions"], "<f4").reshape(-1, 3).astype(np.float64)
    J = np.frombuffer(state["joints"], "<i4").reshape(-1, 4)
    W = np.frombuffer(state["weights"], "<f4").reshape(-1, 4).astype(np.float64)
    n = state["joint_count"]
    if state["method"] == "lbs":
        T = np.frombuffer(state["skin"], "<f4").reshape(n, 3, 4).astype(np.float64)
        M = np.einsum("vi,virc->vrc", W, T[J])  # the blended rows: sum_i w_i S_{n_i}
        return np.einsum("vrc,vc->vr", M, np.c_[P, np.ones(len(P))])
    T = np.frombuffer(state["skin"], "<f4").reshape(n, 2, 4).astype(np.float64)
    q, d = T[J, 0], T[J, 1]  # (v, 4, 4): (x, y, z, w) per influence
    pivot = np.argmax(W, axis=1)  # the largest weight, the first on ties (GLSL's strict > loop)
    qp = q[np.arange(len(P)), pivot]
    w = np.where(np.einsum("vik,vk->vi", q, qp) < 0, -W, W)
    real, dual = np.einsum("vi,vik->vk", w, q), np.einsum("vi,vik->vk", w, d)
    length = np.linalg.norm(real, axis=1, keepdims=True)
    real, dual = real / length, dual / length
    v, s, u, t = real[:, :3], real[:, 3:], dual[:, :3], dual[:, 3:]
    rotated = P + 2 * np.cross(v, np.cross(v, P) + s * P)
    return rotated + 2 * (s * u - t * v + np.cross(v, u))


def _view_of(asset, method: str, animation, time: float) -> mv.SkinnedMeshView:
    view = mv.SkinnedMeshView()
    view.set_mesh(mv.mesh_buffers(asset, method), sum(len(s.joints) for s in asset.skins))
    view.set_frame(asset.skinning_matrices(animation, time), method)
    return view


def _check_skins_like_coursekit(asset, method: str, animation, time: float) -> None:
    got = _replay(_wire(_view_of(asset, method, animation, time)))
    want = np.concatenate(asset.skinned_positions(animation, time, method=method))
    diagonal = np.linalg.norm(np.ptp(want, axis=0))
    assert np.max(np.abs(got - want)) <= 1e-5 * diagonal, (method, time)


CHARACTER = ck.data.character()
ARM = ck.data.robot_arm()


@settings(max_examples=25)
@given(method=st.sampled_from(["rigid", "lbs", "dqs"]), time=st.floats(0.0, 3.0))
def test_the_page_skins_the_character_as_coursekit_does(method, time):
    _check_skins_like_coursekit(CHARACTER, method, 0, time)


@settings(max_examples=10)
@given(method=st.sampled_from(["rigid", "lbs", "dqs"]), time=st.floats(0.0, 3.0))
def test_the_page_skins_the_robot_arm_as_coursekit_does(method, time):
    _check_skins_like_coursekit(ARM, method, 0, time)


@settings(max_examples=15)
@given(method=st.sampled_from(["lbs", "dqs"]), seed=st.integers(0, 2**31 - 1))
def test_the_page_skins_random_poses_as_coursekit_does(method, seed):
    """Random rotations of every joint (far from the clip's poses: signs of the dual quaternions flip)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    asset = CHARACTER
    local = asset.base_pose.matrices().copy()
    axes = rng.normal(size=(len(local), 3))
    angles = rng.uniform(-np.pi, np.pi, len(local))
    for n, (axis, angle) in enumerate(zip(axes, angles)):
        local[n, :3, :3] = local[n, :3, :3] @ Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
    K = ck.hierarchy.forward_kinematics(asset.hierarchy, local)
    S = asset.skinning_matrices_from(K)
    view = mv.SkinnedMeshView()
    view.set_mesh(mv.mesh_buffers(asset, method), sum(len(s.joints) for s in asset.skins))
    view.set_frame(S, method)
    got = _replay(_wire(view))
    m = ck.skinning.method(method)
    want = np.concatenate([m.mesh_positions(p.positions, p.joints, p.weights, S[p.skin]) for p in asset.primitives])
    assert np.max(np.abs(got - want)) <= 1e-5 * np.linalg.norm(np.ptp(want, axis=0))


def test_the_real_character_skins_as_coursekit_does(shared_data, monkeypatch):
    monkeypatch.setenv("COURSEKIT_DATA_DIR", str(shared_data))
    asset = ck.data.load("CesiumMan")
    assert mv.page_unsupported(asset) is None
    for method in ("rigid", "lbs", "dqs"):
        for t in (0.0, 0.7, 1.6):
            _check_skins_like_coursekit(asset, method, 0, t)


def test_the_rigid_bind_is_the_strongest_influence_with_weight_one():
    J, W = mv.influences([[3, 5], [2, 7], [1, 4]], [[0.4, 0.6], [0.5, 0.5], [1.0, 0.0]], rigid=True)
    assert J[:, 0].tolist() == [5, 2, 1]  # a tie goes to the first, as coursekit.skinning.strongest_influence
    assert W.tolist() == [[1, 0, 0, 0]] * 3


def test_the_page_runs_chapter_10s_shaders():
    from coursekit.gpu import shader_source

    for method, name in (("lbs", "lbs"), ("rigid", "lbs"), ("dqs", "dqs")):
        page = mv.vertex_shader(method)
        assert page.startswith("#version 300 es")
        body = shader_source(name).partition("\n")[2]
        # every line of the shipped shader is there, but its attribute `position` and its main()
        kept = [ln for ln in body.splitlines() if ln.strip() not in ("in vec3 position;   // bind-pose vertex", "void main() {")]
        assert all(ln in page for ln in kept), method
        assert "void skin_vertex()" in page and page.count("void main()") == 1


def test_bad_assets_fall_back_to_png(monkeypatch):
    from coursekit.viz.widgets import ch06

    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")
    asset = ck.data.character(influences=4)
    prim = asset.primitives[0]
    too_many = dataclasses.replace(prim, joints=np.c_[prim.joints, prim.joints[:, :1]],
                                   weights=np.c_[prim.weights, np.zeros(len(prim.weights))])
    asset.primitives[0] = too_many
    assert "5 influences" in mv.page_unsupported(asset)
    app = ch06.SkinningApp(asset, backend="pyvista" if render.available() else "matplotlib")
    assert app.view.png_frames and len(app.view.fallbacks) == 1 and app.image.value
    app.time.value = 0.5
    assert app.timings["encode"] > 0  # PNG frames


def test_more_joints_than_the_palette_holds_fall_back(monkeypatch):
    asset = ck.data.character()
    monkeypatch.setattr(mv, "MAX_JOINTS", 16)  # the character has 17
    assert mv.page_unsupported(asset) == "17 joints; the page's palette holds 16"


@pytest.mark.parametrize("make", [lambda: ck.data.character(), lambda: ck.data.robot_arm()], ids=["character", "arm"])
def test_the_course_assets_never_fall_back(make, monkeypatch):
    from coursekit.viz.widgets import ch05, ch06

    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")
    asset = make()
    app = ch05.rigid_skinning_app(asset) if asset.name == "robot_arm" else ch06.SkinningApp(asset)
    if app.scene.backend != "pyvista":
        pytest.skip("no pyvista camera here: the page view needs VTK for its camera and stills")
    assert app.view is app.image and not app.view.fallbacks and not app.view.png_frames
    first = app.view.frame
    app.time.value = 0.5
    assert app.view.frame == first + 1 and app.view.value  # a frame sent, and (no live kernel) the still
    _check_frame_matches(app)


def test_frames_sent_ahead_are_the_frames_of_the_next_play_ticks(monkeypatch):
    """While playing, each message carries the next ticks' palettes: the page plays on without waiting."""
    from coursekit.viz.widgets import ch06

    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")
    app = ch06.SkinningApp(ck.data.character(), method="dqs")
    if app.scene.backend != "pyvista":
        pytest.skip("no pyvista camera here")
    app.play.playing = True
    app.player.tick(3)
    state = _wire(app.view)
    assert state["frame_tick"] == 3 and not app.view.fallbacks
    n, d = app.view.joint_count, app._duration()
    ahead = np.frombuffer(state["ahead"], "<f4").reshape(app.AHEAD, n, 2, 4)
    t = app.time.value
    for k in range(app.AHEAD):
        t = (t + app.player.dt) % d
        got = _replay({**state, "skin": ahead[k].tobytes()})
        want = np.concatenate(app.asset.skinned_positions(0, t, method="dqs"))
        assert np.max(np.abs(got - want)) <= 1e-5 * np.linalg.norm(np.ptp(want, axis=0)), k
    app.play.playing = False
    app.time.value = 0.5
    assert _wire(app.view)["ahead"] == b""  # nothing ahead while paused


def test_cesium_man_never_falls_back(shared_data, monkeypatch):
    from coursekit.viz.widgets import ch06

    monkeypatch.setenv("COURSEKIT_DATA_DIR", str(shared_data))
    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")
    app = ch06.weighted_skinning_app()
    if app.scene.backend != "pyvista":
        pytest.skip("no pyvista camera here")
    assert app.asset.name.lower().startswith("cesium") and not app.view.fallbacks
    for method in ("rigid", "lbs", "dqs"):
        app.method.value = method
        app.time.value = 1.0 if app.time.value != 1.0 else 0.5
        _check_frame_matches(app)


def _check_frame_matches(app) -> None:
    state = _wire(app.view)
    want = np.concatenate(app.asset.skinned_positions(app._clip(), app.time.value, method=app.method.value))
    assert np.max(np.abs(_replay(state) - want)) <= 1e-5 * np.linalg.norm(np.ptp(want, axis=0))


def test_png_mode_is_unchanged_outside_a_live_lab(monkeypatch):
    import ipywidgets as W

    from coursekit.viz.widgets import ch06

    monkeypatch.delenv("COURSEKIT_WIDGET_RENDERER", raising=False)
    app = ch06.SkinningApp(ck.data.character())
    assert type(app.image) is W.Image and app.view is None


# --------------------------------------------------------------------------------------------- the camera


@pytest.mark.skipif(not render.available(), reason="VTK cannot render off screen here")
@settings(max_examples=20)
@given(azimuth=st.floats(-180, 180), elevation=st.floats(-60, 60), angle=st.floats(15, 60),
       aspect=st.floats(0.5, 2.5), seed=st.integers(0, 2**31 - 1))
def test_camera_matrices_project_as_vtk_does(azimuth, elevation, angle, aspect, seed):
    pv = render.pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=[200, 200])
    try:
        cam = plotter.camera
        cam.azimuth, cam.elevation, cam.view_angle = azimuth, elevation, angle
        box = np.array([[-1.0, -0.5, -2.0], [1.5, 2.0, 0.5]])
        plotter.reset_camera(bounds=box.T.ravel().tolist())
        near, far = mv.clipping_range(cam.position, cam.focal_point, box)
        V, P = mv.camera_matrices(cam.position, cam.focal_point, cam.up, cam.view_angle, aspect, near, far)
        cam.clipping_range = (near, far)
        vtk = np.array([[cam.GetCompositeProjectionTransformMatrix(aspect, -1, 1).GetElement(r, c) for c in range(4)]
                        for r in range(4)])
        pts = np.random.default_rng(seed).uniform(box[0], box[1], size=(50, 3))
        h = np.c_[pts, np.ones(len(pts))]
        ours, theirs = (P @ V @ h.T).T, (vtk @ h.T).T
        np.testing.assert_allclose(ours[:, :3] / ours[:, 3:], theirs[:, :3] / theirs[:, 3:], atol=1e-9)
        ndc = ours[:, :3] / ours[:, 3:]
        assert np.all(np.abs(ndc[:, 2]) <= 1)  # the box lies between the near and far planes
    finally:
        plotter.close()


# -------------------------------------------------------------------------------------------- the browser

pytest_browser = pytest.mark.browser


def _mask(rgb: np.ndarray, background: np.ndarray) -> np.ndarray:
    return np.abs(rgb.astype(int) - background.astype(int)).sum(axis=-1) > 30


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def _keep(canvas: np.ndarray, still: np.ndarray, name: str) -> None:
    """Side by side in the temp folder, to look at when a comparison fails."""
    import tempfile
    from pathlib import Path

    from PIL import Image

    h = max(len(canvas), len(still))
    pad = lambda a: np.pad(a, ((0, h - len(a)), (0, 0), (0, 0)), constant_values=255)  # noqa: E731
    folder = Path(tempfile.gettempdir()) / "coursekit-browser"
    folder.mkdir(exist_ok=True)
    Image.fromarray(np.concatenate([pad(canvas), pad(still)], axis=1)).save(folder / f"meshview-{name}.png")


def _decode(data_url_or_png) -> np.ndarray:
    from PIL import Image

    raw = data_url_or_png
    if isinstance(raw, str):
        raw = base64.b64decode(raw.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB"))


# Each view's canvas (if it shows: drawn and read at once, see meshview.js's ckSnapshot) and its still (the <img>'s PNG, redrawn into a canvas), as data URLs.
_CANVASES = """() => [...document.querySelectorAll('.ck-mesh-view')].map(v => {
  const canvas = v.querySelector('canvas'), img = v.querySelector('img');
  const copy = document.createElement('canvas');
  copy.width = img.naturalWidth; copy.height = img.naturalHeight;
  copy.getContext('2d').drawImage(img, 0, 0);
  return {frame: Number(v.getAttribute('data-ck-frame')), still: copy.toDataURL('image/png'),
          canvas: canvas.style.display !== 'none' ? v.ckSnapshot() : null};
})"""


def _frames(page) -> list[int]:
    return page.evaluate("() => [...document.querySelectorAll('.ck-mesh-view')].map(v => Number(v.getAttribute('data-ck-frame')))")


def _lab_notebook(tb, root, name: str, code: str) -> str:
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(code)]
    nbformat.write(nb, root / name)
    return name


@pytest.fixture(scope="module")
def lab_and_browser(tmp_path_factory):
    tb = pytest.importorskip("test_browser")
    if not render.available():
        pytest.skip("VTK cannot render off screen here (the stills and the camera need it)")
    root = tmp_path_factory.mktemp("meshview-root")
    home = tmp_path_factory.mktemp("meshview-home")
    # no course data: chapter 06's app takes the built-in character, as a student without data sees it
    lab = tb.Lab(root, home, extra_env={"COURSEKIT_DATA_DIR": str(home / "none"),
                                        "COURSEKIT_DATA_URL": "http://127.0.0.1:9/"})
    try:
        with tb.launched() as browser:
            yield tb, root, lab, browser
    finally:
        lab.stop()


@contextlib.contextmanager
def _app_page(lab_and_browser, name: str, code: str):
    """A page that ran ``code`` in a notebook of its own and shows a mesh view; on leaving, no console
    error of ours and no request to a port other than the lab's (nothing from the network)."""
    tb, root, lab, browser = lab_and_browser
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    refused = tb._refuse_other_ports(context, lab.port)
    page = context.new_page()
    page.set_default_timeout(float(os.environ.get("COURSEKIT_BROWSER_TIMEOUT_MS", 120_000)))
    console: list[str] = []
    page.on("console", lambda m: console.append(f"{m.type}: {m.text}") if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: console.append(f"pageerror: {e}"))
    try:
        tb._open(page, lab, _lab_notebook(tb, root, name, code))
        tb._run_all(page)
        page.locator(".ck-mesh-view canvas").first.wait_for(state="visible")
        yield page
        # JupyterLab itself may warn (a slow plugin, a settings schema); ours say "coursekit", or are errors
        ours = [c for c in console if c.startswith(("error", "pageerror")) or "coursekit" in c]
        assert not ours, ours
        assert not refused, f"the page asked for ports other than the lab's: {refused[:3]}"
    finally:
        context.close()
        lab.delete_sessions()


def _move_and_wait(page, presses: int) -> None:
    """Press the first slider's right arrow, then wait for every mesh view's new frame and new still."""
    tb = pytest.importorskip("test_browser")
    frames = _frames(page)
    stills = page.evaluate("() => [...document.querySelectorAll('.ck-mesh-view img')].map(i => i.src)")
    handle = page.locator(tb.SLIDER).first
    handle.focus()
    for _ in range(presses):
        handle.press("ArrowRight")
    page.wait_for_function(f"[...document.querySelectorAll('.ck-mesh-view')].every((v, i) => "
                           f"v.getAttribute('data-ck-frame') > {frames}[i])")
    # the still of the new frame comes once nothing has moved for 0.3 s (then the kernel renders it)
    page.wait_for_function(f"[...document.querySelectorAll('.ck-mesh-view img')].every((m, i) => "
                           f"m.src !== {stills}[i] && m.complete)")
    page.wait_for_timeout(500)


@pytest_browser
def test_the_page_draws_chapter_06s_character_like_the_still(lab_and_browser):
    code = "import coursekit as ck\napp = ck.viz.widgets.ch06.weighted_skinning_app()\napp"
    with _app_page(lab_and_browser, "ch06.ipynb", code) as page:
        _move_and_wait(page, 5)
        (shot,) = page.evaluate(_CANVASES)
        assert shot["canvas"], "the canvas should show once the page has drawn"
        canvas, still = _decode(shot["canvas"]), _decode(shot["still"])
        _keep(canvas, still, "ch06")
        assert canvas.shape == still.shape == (880, 1120, 3)  # 560 x 440 CSS pixels at 2x
        background = np.array([255, 255, 255])  # pyvista's document theme: white
        assert np.array_equal(canvas[2, 2], background) and np.array_equal(still[2, 2], background)
        # the key (colour bar) is HTML over the canvas, and drawn into the still: compare left of it
        a, b = _mask(canvas[:, :850], background), _mask(still[:, :850], background)
        # two rasterizers and two lightings (a headlight here, VTK's light kit there): the silhouettes
        # differ in edge pixels only (IoU 0.999 measured), while the still of the next slider step
        # (0.05 s on) overlaps this one's by 0.84, and the camera turned by 5 degrees by 0.85
        assert _iou(a, b) > 0.95, _iou(a, b)


@pytest_browser
def test_the_candy_wrappers_panels_are_drawn_in_the_page(lab_and_browser):
    code = "import coursekit as ck\napp = ck.viz.widgets.ch09.candy_wrapper_app(degrees=148)\napp"
    with _app_page(lab_and_browser, "ch09.ipynb", code) as page:
        _move_and_wait(page, 1)  # 148 -> 150 degrees of twist
        lbs, dqs = page.evaluate(_CANVASES)
        background = np.array([255, 255, 255])
        masks = []
        for shot, name in ((lbs, "lbs"), (dqs, "dqs")):
            canvas, still = _decode(shot["canvas"]), _decode(shot["still"])
            canvas = canvas[::2, ::2]  # 2x canvas, 1x still
            _keep(canvas, still, f"ch09-{name}")
            assert canvas.shape == still.shape, (canvas.shape, still.shape)
            a, b = _mask(canvas[30:], background), _mask(still[30:], background)  # below the labels
            # 0.97 (LBS) and 0.98 (DQS) measured: the still has the panels' border line and its edges
            # are a pixel wide at 1x; LBS against DQS (below) is 0.75
            assert _iou(a, b) > 0.93, _iou(a, b)
            masks.append(a)
        # at 150 degrees of twist LBS pinches the middle of the tube, DQS keeps it round
        assert _iou(*masks) < 0.85 and masks[0].sum() < masks[1].sum()


def test_the_tube_app_sends_its_leg_as_s_and_its_target(monkeypatch):
    """Chapter 07's leg in the page: the wire skins to the IK pose's vertices, with the chain and the target."""
    from coursekit.viz.widgets import ch07

    monkeypatch.setenv("COURSEKIT_WIDGET_RENDERER", "page")
    if not render.available():
        pytest.skip("VTK cannot render off screen here (the tube app draws with matplotlib)")
    app = ch07.tube_app(background=False)
    assert app.image is app.view and not app.view.fallbacks
    for x, pole in ((1.0, (0.0, 1.0, 0.0)), (-3.0, (0.0, 0.0, 1.0))):
        app.sliders["x"].value = x
        app.pole.value = pole
        state = _wire(app.view)
        got, want = _replay(state), app.limb.vertices
        assert np.max(np.abs(got - want)) <= 1e-5 * np.linalg.norm(np.ptp(want, axis=0))
        target = [s.value for s in app.sliders.values()]
        assert app.view.marker == pytest.approx(target)
        chain = np.frombuffer(state["skeleton"], "<f4").reshape(-1, 3)
        np.testing.assert_allclose(chain, app.limb.result.positions, atol=1e-5)
    assert app.image.value[:4] == b"\x89PNG"  # the still: the pyvista frame (drawn in the caller here)


@pytest_browser
def test_the_tube_leg_is_drawn_in_the_page_like_the_still(lab_and_browser):
    code = "import coursekit as ck\napp = ck.viz.widgets.ch07.tube_app()\napp"
    with _app_page(lab_and_browser, "tube.ipynb", code) as page:
        _move_and_wait(page, 1)  # x 2.0 -> 2.1
        (shot,) = page.evaluate(_CANVASES)
        canvas, still = _decode(shot["canvas"]), _decode(shot["still"])
        assert canvas.shape == (960, 1280, 3) and still.shape == (480, 640, 3)  # drawn at 2x, the still at 1x
        canvas = canvas[::2, ::2]
        _keep(canvas, still, "ch07-tube")
        background = np.array([255, 255, 255])
        # the still's axes widget sits in the lower left corner: compare above it
        a, b = _mask(canvas[:380], background), _mask(still[:380], background)
        assert a.sum() > 2000 and _iou(a, b) > 0.9, (a.sum(), _iou(a, b))
