"""Interactive app of chapter 06 (and, with a rigid default, of chapter 05): a skinned character, live.

Choose the animation, scrub its time or press Play, pick the joint whose weights colour the mesh (the
slides' "paint skin weights" view), and switch between rigid bind, linear blend skinning and (once
chapter 09's code is there) dual quaternion skinning.

Every frame runs the slides' loop -- sample the pose, FK (K), S = K B, the weighted sums -- then writes
the new points into the scene that was built once (:class:`coursekit.viz.SkinnedScene`), renders it off
screen and shows the frame as a PNG in an ``ipywidgets.Image`` (see :mod:`coursekit.viz.widgets.base`).
Nothing is rebuilt per frame, and the same code runs in JupyterLab, under nbval and headless. The readout shows how long skinning and
drawing took, so you can see that the skinning itself is the cheap part.

In a live JupyterLab (:func:`~coursekit.viz.widgets.base.page_rendering`) the browser draws instead, as a
game engine does: a :class:`~coursekit.viz.widgets.meshview.SkinnedMeshView` holds the mesh on the page's
GPU and a frame sends only S = K B (or its dual quaternions) and the joints; the vertex shader skins.
The pyvista still is then made only once nothing has moved for :attr:`SkinningApp.settle` seconds.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ...assets import SkinnedAsset
from ..figure import image_png
from ..skinning import SkinnedScene
from .base import App, Player, Settle, page_rendering

__all__ = ["SkinningApp", "weighted_skinning_app", "default_character", "clip_bounds"]

#: Fraction of the clip's box added on every side, so that the character never touches the frame.
FRAME_MARGIN = 0.04


def clip_bounds(asset: SkinnedAsset, animation, fps: float = 20.0, method: str = "lbs") -> np.ndarray:
    r"""The box around every skinned vertex in every frame of a clip: ``(2, 3)``, lowest then highest corner.

    Frames are the clip's times :math:`t_k = k / \mathrm{fps}` for :math:`0 \le t_k \le` duration, and
    the last time itself: the frames the app's time slider (step :math:`1/\mathrm{fps}`) and Play
    show. ``animation=None`` is the base pose. The camera is set from this box once per clip, so that
    a raised hand or a head that only moves up later in the clip stays in view, and the view does not
    jump while it plays.

    Parameters
    ----------
    asset : SkinnedAsset
    animation : int, str or None
        The clip.
    fps : float
        Frames per second of the slider and Play.
    method : str
        Skinning method the frames are skinned with.

    Returns
    -------
    (2, 3) float
        World-space ``[lo, hi]`` (metres, the asset's axes).
    """
    if animation is None:
        times = np.zeros(1)
    else:
        d = float(asset.animation(animation).duration)
        times = np.unique(np.append(np.arange(0.0, d, 1.0 / float(fps)), d))
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for t in times:
        pts = np.concatenate(asset.skinned_positions(animation, float(t), method=method))
        lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    return np.stack([lo, hi])

_METHOD_LABELS = {"rigid": "rigid bind", "lbs": "linear blend", "dqs": "dual quaternion"}


def default_character() -> SkinnedAsset:
    """CesiumMan from the course data where it can be had (local folder or download), else the built-in character."""
    from ... import data

    try:
        return data.load("CesiumMan")
    except Exception:  # no data folder and no network: the procedural character is always there
        return data.character()


def _methods(allowed) -> list[str]:
    from ... import skinning as sk

    return [m for m in allowed if m in sk.METHODS]


class SkinningApp(App):
    """Animation, time, Play, weights joint and skinning method driving one in-place :class:`SkinnedScene`.

    Parameters
    ----------
    asset : SkinnedAsset, optional
        Default: :func:`default_character`.
    method : {"lbs", "rigid", "dqs"}
    joint : int or str, optional
        Whose weights colour the mesh; default the joint with the most vertices under it.
    methods : sequence of str
        The methods offered ("dqs" only when :func:`coursekit.skinning.dqs` exists).
    backend : {"auto", "pyvista", "matplotlib"}
    size : (int, int)
        CSS pixels of the view.
    view_scale : float
        Image pixels per CSS pixel of the 3D view. 2 (the default) renders twice the size shown,
        without multisampling: crisp on a high-DPI screen, smoothed by the browser's downscale on
        others, and on software OpenGL (llvmpipe) about as fast as 1x with 4x MSAA
        (2x: 24 ms a render, 1x with MSAA: 49 ms, measured on a 2-core machine). At 1 the render is multisampled.
    fps : int
        Frames per second of Play.

    Attributes
    ----------
    scene : SkinnedScene
    view : SkinnedMeshView or None
        The page-drawn view (a live JupyterLab; also :attr:`image` then), None with PNG frames.
    timings : dict
        Milliseconds of the last frame: ``skin`` (pose, FK, S = K B, skinning), ``draw`` (points into
        the scene and render), ``encode`` (PNG), ``total``. With the page drawing, what the kernel
        spends: ``skin`` is the pose, FK and S = K B (the vertices are skinned on the page's GPU),
        ``draw`` packing and sending the frame, ``encode`` 0; the page's own draw time is
        ``view.page_ms``.
    player : Player
    widget : ipywidgets.VBox
    """

    #: Seconds without a new frame before the page view's PNG still (``view.value``) is made again.
    settle = 0.3

    def __init__(self, asset: SkinnedAsset | None = None, method: str = "lbs", joint=None,
                 methods=("rigid", "lbs", "dqs"), backend: str = "auto", size=(560, 440), fps: int = 20,
                 background: bool | None = None, view_scale: float = 2.0):
        import ipywidgets as W

        super().__init__(background)
        self.asset = default_character() if asset is None else asset
        self.methods = _methods(methods)
        if method not in self.methods:
            method = self.methods[0]
        names = self.asset.hierarchy.names
        joints = sorted({int(j) for s in self.asset.skins for j in s.joints})
        if joint is None:
            joint = _default_joint(self.asset, joints)
        joint = self.asset.hierarchy.index(joint)
        clips = [c.name for c in self.asset.animations]
        self.fps = int(fps)
        style = {"description_width": "80px"}
        self.animation = W.Dropdown(options=clips or ["(base pose)"], description="animation", style=style,
                                    layout=W.Layout(width="260px"))
        duration = self._duration()
        self.time = W.FloatSlider(value=0.0, min=0.0, max=max(duration, 1e-3), step=1.0 / self.fps, description="time (s)",
                                  readout_format=".2f", style=style, continuous_update=True, layout=W.Layout(width="420px"))
        self.player = Player(self, self._advance, int(1000 / self.fps))
        self.player.moves(self.time)
        self.play = self.player.play
        self.joint = W.Dropdown(options=[(names[j], j) for j in joints], value=joint, description="weights of",
                                style=style, layout=W.Layout(width="260px"))
        self.method = W.ToggleButtons(options=[(_METHOD_LABELS[m], m) for m in self.methods], value=method,
                                      description="skinning", style={"description_width": "80px", "button_width": "150px"})
        self.xray = W.Checkbox(value=False, description="x-ray (see the skeleton)", indent=False)
        self.readout = W.HTML()
        credit = self.asset.attribution or "coursekit's own procedural asset"
        self.credit = W.HTML(f"<small>{self.asset.name}: {credit}</small>")
        self.view_scale = float(view_scale)
        pixels = tuple(int(round(n * self.view_scale)) for n in size)
        self.scene = SkinnedScene(self.asset, self._clip(), 0.0, method, joint, backend=backend, window_size=pixels,
                                  title=None, pixel_ratio=self.view_scale)
        self.view = self._page_view(size) if page_rendering() else None
        if self.view is not None:
            self.player.drive(self.view)  # in the page: Play's ticks reach the view at once
        self.image = self.image_widget() if self.view is None else self.view
        self.timings: dict = {}
        self.history: list[dict] = []
        self._bounds: dict = {}
        self._frame_clip()
        self.on(self.animation, self._on_animation)
        for w in (self.time, self.joint, self.method, self.xray):
            self.on(w)
        self.widget = W.VBox([
            W.HBox([self.animation, self.joint]),
            W.HBox([self.play, self.time]),
            W.HBox([self.method, self.xray]),
            self.image,
            self.readout,
            self.credit,
        ])
        self.start()

    # -- state ----------------------------------------------------------------------------------------

    def _clip(self):
        return None if not self.asset.animations else self.animation.value

    def _duration(self) -> float:
        if not self.asset.animations:
            return 0.0
        return float(self.asset.animation(self.animation.value).duration)

    # -- the page view ----------------------------------------------------------------------------------

    def _page_view(self, size):
        """The page-drawn view of :attr:`asset` (its mesh sent once), falling back to PNG frames where it must."""
        from . import meshview as mv

        view = mv.SkinnedMeshView(size=size, view_scale=self.view_scale)
        self._still = True
        self._settle = Settle(self._ask_still, self.settle)
        self._sent: dict = {}
        self._poses: dict = {}
        why = mv.page_unsupported(self.asset)
        if why is None and self.scene.backend != "pyvista":
            why = "no pyvista camera and stills here (VTK cannot render)"
        if why is not None:
            view.fall_back(why)  # the first draw (start()) is then a PNG frame
            return view
        view.on_fallback(lambda _reason: self.redraw())  # the page has no WebGL2: PNG frames from now on
        from ..skinning import skeleton_segments

        _, bones = skeleton_segments(self.asset, self.asset.world_transforms(self._clip(), 0.0))
        joints = sum(len(s.joints) for s in self.asset.skins)
        view.set_mesh(mv.mesh_buffers(self.asset, self.method.value), joints, bones)
        self._sent["influences"] = self.method.value == "rigid"
        renderer = self.scene.plotter.renderer
        view.background = mv.hex_colors([renderer.GetBackground()])[0]
        return view

    def _page_colors(self) -> None:
        """The mesh's colours and key as the still's: the joint's weights (viridis), or the rigid bind's joints."""
        import matplotlib

        from .. import skinning as V
        from . import meshview as mv

        method, joint = self.method.value, self.joint.value
        name = self.asset.hierarchy.names[joint]
        if method == "rigid":
            rgba = V.rigid_face_colors(self.asset, self.scene._faces, joint)
            entries = V._legend_entries(self.asset, joint)[:V._LEGEND_MAX]
            key = {"kind": "legend", "title": "", "entries": [[n, c] for (n, _), c in
                                                             zip(entries, mv.hex_colors([c for _, c in entries]))]}
            self.view.set_colors(rgba, "face", key)
        else:
            cmap = matplotlib.colormaps[V._CMAP]
            key = {"kind": "bar", "title": f"weight of\n{name}", "stops": mv.hex_colors(cmap(np.linspace(0, 1, 9)))}
            self.view.set_colors(cmap(np.clip(V._colors(self.asset, joint, method), 0, 1)), "vertex", key)

    #: Frames whose S and joint positions :meth:`_pose` keeps (a few kilobytes each).
    POSES_KEPT = 2048

    def _pose(self, clip, t: float):
        """S = K B per skin and the joint positions ``(m, 3)`` at time ``t`` of ``clip``, kept per frame.

        The slider's and Play's times repeat (a clip loops on a grid of 1/fps), and sampling the pose
        and FK cost more than sending the frame, so each frame's result is kept (up to
        :attr:`POSES_KEPT`); :meth:`_frame_clip` fills the grid of the clip up front.
        """
        from ..skinning import skeleton_segments

        key = (clip, round(float(t), 9))
        hit = self._poses.get(key)
        if hit is None:
            K = self.asset.world_transforms(clip, float(t))
            hit = (self.asset.skinning_matrices_from(K), skeleton_segments(self.asset, K)[0])
            if len(self._poses) < self.POSES_KEPT:
                self._poses[key] = hit
        return hit

    #: Play ticks sent ahead of the frame while playing (the page draws them as the ticks come).
    AHEAD = 10

    def _ahead(self, clip) -> list:
        """While playing, the frames of the next :attr:`AHEAD` ticks, as :meth:`_advance` will make them."""
        d = self._duration()
        if not self.play.playing or d <= 0:
            return []
        t, out = self.time.value, []
        for _ in range(self.AHEAD):
            t = (t + self.player.dt) % d
            out.append(self._pose(clip, t))
        return out

    def _ask_still(self) -> None:
        if self.play.playing:
            self._settle.poke()  # frames slower than `settle` (a busy machine): no still between Play's frames
            return
        self._still = True
        self.redraw()

    def _draw_page(self) -> None:
        """Send the frame to the page (and, once things settle, the pyvista still); sets :attr:`timings`."""
        from . import meshview as mv

        t0 = _time.perf_counter()
        method, clip = self.method.value, self._clip()
        S, joints = self._pose(clip, self.time.value)
        t1 = _time.perf_counter()
        view = self.view
        with view.hold_sync():
            if self._sent.get("influences") != (method == "rigid"):  # the rigid bind has its own influences
                view.set_influences(mv.mesh_buffers(self.asset, method), method)
                self._sent["influences"] = method == "rigid"
            if self._sent.get("colors") != (method == "rigid", self.joint.value):
                self._page_colors()
                self._sent["colors"] = (method == "rigid", self.joint.value)
            view.xray = self.xray.value
            view.set_frame(S, method, joints, tick=self.player._last, ahead=self._ahead(clip))
        t2 = _time.perf_counter()
        still, self._still = self._still or not self.redraws.background, False
        if still:
            self._draw_png(self.view)
        else:
            self._settle.poke()
        self.timings = {"skin": 1e3 * (t1 - t0), "draw": 1e3 * (t2 - t1), "encode": 0.0, "total": 1e3 * (t2 - t0)}
        self.history.append(self.timings)
        # the page times its WebGL calls only: the GPU (or SwiftShader) finishes the frame after them
        page = "" if view.page_ms is None else f"; the page's WebGL calls {view.page_ms:.1f} ms"
        if self.play.playing and t2 - self._sent.get("readout", -1.0) < 0.5:
            return  # while playing, a new readout twice a second: each one is a message and a layout in the page
        self._sent["readout"] = t2
        self.readout.value = (
            f"<code>{self.asset.vertex_count:,} vertices, {_METHOD_LABELS[method]}: S = K B and the joints "
            f"{self.timings['skin']:.1f} ms (each frame's pose and FK made once, then kept), "
            f"sent in {self.timings['draw']:.1f} ms; skinned and drawn by the "
            f"page's GPU (WebGL2){page}</code>"
        )

    def draw(self) -> None:
        """Skin and draw the current frame; sets :attr:`timings` (milliseconds)."""
        if self.view is not None and not self.view.png_frames:
            self._draw_page()
            return
        self._draw_png(self.image)
        self.history.append(self.timings)
        n = self.asset.vertex_count
        self.readout.value = (
            f"<code>{n:,} vertices, {_METHOD_LABELS[self.method.value]}: skin {self.timings['skin']:.1f} ms, "
            f"draw {self.timings['draw']:.1f} ms, image {self.timings['encode']:.1f} ms "
            f"({self.scene.backend})</code>"
        )

    def _draw_png(self, image) -> None:
        """Skin in the kernel, render with the scene's back end and show the PNG in ``image``; sets :attr:`timings`."""
        t0 = _time.perf_counter()
        if self.scene.xray != self.xray.value:
            self.scene.set_xray(self.xray.value)
        tm = self.scene.update(animation=self._clip(), time=self.time.value, method=self.method.value,
                               joint=self.joint.value, render_now=False)
        t1 = _time.perf_counter()
        rgb = self.scene.screenshot()  # renders once
        t2 = _time.perf_counter()
        self.show_png(image, image_png(rgb), scale=self.view_scale)
        t3 = _time.perf_counter()
        self.timings = {
            "skin": 1e3 * tm["skin"],
            "draw": 1e3 * (tm["draw"] + t2 - t1),
            "encode": 1e3 * (t3 - t2),
            "total": 1e3 * (t3 - t0),
        }

    def frame_times(self) -> dict:
        """Median milliseconds per frame over the frames drawn so far (``skin``, ``draw``, ``encode``, ``total``)."""
        if not self.history:
            return {}
        return {k: float(np.median([h[k] for h in self.history])) for k in self.history[0]}

    # -- events ---------------------------------------------------------------------------------------

    def _advance(self, seconds: float, ticks: int):
        d = self._duration()
        if d <= 0:
            return False  # the base pose: nothing moves
        with self.quiet(self.time):
            self.time.value = (self.time.value + seconds) % d

    def _on_animation(self, _change) -> None:
        d = self._duration()
        with self.quiet(self.time):
            self.time.max = max(d, 1e-3)
            self.time.value = 0.0
        self._frame_clip()

    def bounds(self) -> np.ndarray:
        """The current clip's box over all its frames (:func:`clip_bounds`), with :data:`FRAME_MARGIN`; ``(2, 3)``."""
        clip = self._clip()
        if clip not in self._bounds:
            lo, hi = clip_bounds(self.asset, clip, self.fps)
            pad = FRAME_MARGIN * (hi - lo).max()
            self._bounds[clip] = np.stack([lo - pad, hi + pad])
        return self._bounds[clip]

    def _frame_clip(self) -> None:
        """Point the camera at the whole clip (every frame's box), not only at its first frame."""
        from itertools import product

        from .. import render
        from ..skinning import setup_axes

        box = self.bounds()
        if self.scene.backend == "pyvista":
            with render.RENDER_LOCK:
                render.gl_call(self.scene.plotter.reset_camera, bounds=box.T.ravel().tolist())
            if self.view is not None and not self.view.png_frames:
                self.view.set_camera(self.scene.plotter.camera, box)  # the page frames the clip as the still does
                clip, step = self._clip(), self.time.step
                for k in range(int(self.time.max / step) + 1):  # the slider's grid, as the widget rounds it
                    self._pose(clip, round(k * step, 9) if k * step <= self.time.max else self.time.max)
            return
        corners = np.array(list(product(*box.T)))
        ax = self.scene.ax
        setup_axes(ax, corners, (ax.elev, ax.azim), self.scene.up)


def _default_joint(asset, joints) -> int:
    """A joint whose weights show blending well: a leg's if there is one (it bends in a walk), else the
    joint with the most vertices it shares with others (weight between 0.2 and 0.8)."""
    names = asset.hierarchy.names
    shared = {j: sum(float(np.sum((w > 0.2) & (w < 0.8))) for w in _weights_of(asset, j)) for j in joints}
    legs = [j for j in joints if any(k in names[j].lower() for k in ("thigh", "leg", "knee"))]
    pool = [j for j in legs if shared[j] > 0] or list(joints)
    return max(pool, key=lambda j: shared[j]) if pool else 0


def _weights_of(asset, joint):
    from ..skinning import joint_weights

    return joint_weights(asset, joint)


def weighted_skinning_app(asset: SkinnedAsset | None = None, method: str = "lbs", joint=None, **kwargs) -> SkinningApp:
    """Chapter 06's app: a weighted bind (CesiumMan, else the built-in character), its weights and its animation.

    Returns
    -------
    SkinningApp
        Display it as the last expression of a cell.
    """
    return SkinningApp(asset, method=method, joint=joint, **kwargs)
