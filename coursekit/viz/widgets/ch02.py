"""Interactive apps of chapter 02: the cut-out puppet, and the Godot gBot rig when its data is available.

:func:`puppet_app`: while the Play widget runs, every tick updates all of the rig's keyframe
controllers (one per animated part, one for the skeleton): the parts' sprites change cells on their
own clocks while the skeleton moves through its 4 key poses, interpolated as chosen (Catmull-Rom,
linear or step). The right panel plots one joint channel over the loop for all three, with the
current pose marked. :func:`gbot_app`: an animation dropdown and a time slider for gBot.
"""

from __future__ import annotations

import copy

import numpy as np

from .base import App, Player
from .live import LiveFigure

__all__ = ["PuppetApp", "puppet_app", "puppet_figure", "GBotApp", "gbot_app"]


def _snapshot(rig):
    """A copy of the rig's playheads (the meshes and images are shared): what one frame draws."""
    r = copy.copy(rig)
    r.skeleton_controller = copy.copy(rig.skeleton_controller)
    r.part_controllers = {k: copy.copy(c) for k, c in rig.part_controllers.items()}
    return r


def _looped(t: float, seconds: float, length: float) -> float:
    """gBot's time ``seconds`` after ``t`` on an animation of ``length`` seconds that loops."""
    return (t + seconds) % length


def _updated(rig, dt: float):
    """A snapshot of ``rig`` one ``update(dt)`` on (the Play's next tick; ``rig`` is unchanged)."""
    return _snapshot(rig).update(dt)


def _playheads(rig) -> tuple:
    """What a frame of the puppet shows, as a key: the interpolation and every controller's playhead."""
    return rig.interpolation, tuple((c.current, round(c.time, 9)) for c in rig.controllers)


def puppet_figure(rig, channel: tuple[str, str] = ("leg_front", "angle")):
    """The rig now, and one channel of one joint over the key-pose loop for the three interpolations."""
    fig = _puppet_canvas(rig, channel)
    _draw_puppet(fig.axes, rig, channel)
    return fig


_METHODS = (("catmull-rom", "-"), ("linear", "--"), ("step", ":"))


def _puppet_canvas(rig, channel: tuple[str, str]):
    """What stays while the puppet plays: the rig's empty axes, the channel's three curves and its keys.

    The curve of ``rig.interpolation`` is drawn thicker, so the app makes a new canvas when it changes.
    """
    from ...animation import sample_keys
    from ...cutout import CHANNELS
    from ..figure import Figure

    fig = Figure(figsize=(8.6, 4.5))
    fig.subplots_adjust(left=0.03, right=0.98, bottom=0.2, top=0.91, wspace=0.15)
    a0, a1 = fig.subplots(1, 2, gridspec_kw=dict(width_ratios=(1, 1.4)))
    a0.set(xlim=(-70, 70), ylim=(-5, 225), aspect="equal", xticks=[], yticks=[])
    j, c = rig.hierarchy.index(channel[0]), CHANNELS.index(channel[1])
    k = rig.key_poses.shape[0]
    s = np.linspace(0, k, 161)
    for method, style in _METHODS:
        a1.plot(s, sample_keys(rig.key_poses[:, j, c], s, method), style, lw=2 if method == rig.interpolation else 1,
                label=method)
    a1.plot(np.arange(k + 1), np.append(rig.key_poses[:, j, c], rig.key_poses[0, j, c]), "o", color="crimson")
    a1.set_xlabel("key parameter s = current + param (skeleton controller)")
    a1.set_ylabel(f"{channel[0]} {channel[1]}")
    a1.set_title(f"{rig.controller_count} keyframe controllers: skeleton + {rig.controller_count - 1} animated parts",
                 fontsize=9)
    # below the axes: inside, some channel's curve would run under it wherever it went
    a1.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
    return fig


def _draw_puppet(axes, rig, channel: tuple[str, str], cells: dict | None = None) -> None:
    """What the playheads change: the rig's parts and joints, its title, the current pose on the channel's curves."""
    from ...cutout import CHANNELS
    from ..figure import title_text
    from ..sprites import draw_rig, rig_title

    a0, a1 = axes
    draw_rig(a0, rig, cells=cells)
    title_text(a0, rig_title(rig), fontsize=9)
    j, c = rig.hierarchy.index(channel[0]), CHANNELS.index(channel[1])
    sp = rig.pose_parameter
    a1.axvline(sp, color="0.4", lw=1)
    a1.plot([sp], [rig.local_channels()[j, c]], "s", color="k")


class PuppetApp(App):
    """Play the cut-out puppet.

    Attributes
    ----------
    rig : CutoutRig
    player : Player
    play, time, interpolation, rate : ipywidgets
    image : ipywidgets.Image
    widget : ipywidgets.VBox
    """

    #: Frames of the first Play ticks go to the page once the figure rests (App.prefetch_play).
    prefetch_play = True

    def __init__(self, rig=None, interval: int = 50, dpi: int = 66, background: bool | None = None):
        import ipywidgets as W

        from ...data import puppet

        super().__init__(background)
        self.rig = puppet() if rig is None else rig
        self.interval = int(interval)
        self.dpi = dpi
        total = self.rig.skeleton_controller.total_duration
        self.player = Player(self, interval=self.interval, update=lambda dt: self.rig.update(dt))
        self.play = self.player.play
        self.time = W.FloatSlider(value=0.0, min=0.0, max=total, step=total / 100, description="skeleton t",
                                  readout_format=".2f")
        self.player.follow = self.time  # as in ch01: set after the Play is made
        self.interpolation = W.Dropdown(options=["catmull-rom", "linear", "step"], value=self.rig.interpolation,
                                        description="pose to pose", style={"description_width": "initial"})
        self.rate = W.FloatSlider(value=1.0, min=-2.0, max=2.0, step=0.25, description="rate")
        self.readout = W.HTML()
        self.image = self.figure_widget()
        self.player.drive(self.image)
        self.channel = ("leg_front", "angle")
        self.live: LiveFigure | None = None  # made by the first draw, again when the interpolation changes
        self._live_interpolation = ""
        self._cells: dict = {}  # the parts' cell images, made once (draw_rig)
        self.on(self.time, lambda ch: self.rig.skeleton_controller.seek(ch["new"]))
        self.on(self.interpolation, lambda ch: setattr(self.rig, "interpolation", ch["new"]))
        self.on(self.rate, self._on_rate)
        self.widget = W.VBox([W.HBox([self.play, self.time]), W.HBox([self.interpolation, self.rate]),
                              self.readout, self.image])
        self.start()

    def step(self, dt: float, times: int = 1) -> None:
        """Advance every controller of the rig ``times`` times by ``dt`` seconds and redraw (:meth:`Player.step`)."""
        self.player.step(dt, times)

    def _on_rate(self, change):
        for c in self.rig.controllers:
            c.rate = change["new"]
        return False  # the rate matters from the next tick on

    def draw(self) -> None:
        with self.lock:  # the playheads as they are now; ticks may move them on while the figure draws
            rig = _snapshot(self.rig)
            tick = self.player.value
            coming = self.player.upcoming(rig, _updated)
        if self.live is None or self._live_interpolation != rig.interpolation:  # another curve is the thick one
            self.live = LiveFigure(_puppet_canvas(rig, self.channel), dpi=self.dpi * self.scale)
            self._live_interpolation = rig.interpolation
        axes = self.live.fig.axes

        def frame(rig):
            return lambda: _draw_puppet(axes, rig, self.channel, self._cells)

        self.show_live(self.image, self.live, frame(rig), key=_playheads(rig), tick=tick,
                       ahead=[(_playheads(r), frame(r)) for r in coming])
        if not self.player.due():
            return  # while playing, the slider and readout a few times a second (the figure every tick)
        sc = rig.skeleton_controller
        self.player.show_playhead(sc.time)
        frames = rig.part_frames()
        parts = ", ".join(f"{n}: cell {frames[i]}" for i, n in enumerate(p.name for p in rig.parts)
                          if n in rig.part_controllers)
        self.readout.value = (f"<code>skeleton: key pose {sc.current}, param {sc.param:.2f} &nbsp;|&nbsp; {parts}</code>")


def puppet_app(rig=None, background: bool | None = None) -> PuppetApp:
    """Chapter 02's app: the cut-out puppet with Play, a skeleton time slider, the interpolation and a rate."""
    return PuppetApp(rig, background=background)


class GBotApp(App):
    """gBot from Godot's Skeleton2D demo: pick an animation, scrub or play its time.

    Where the data cannot be had, :attr:`widget` is a one-line notice and :attr:`scene` is None.
    """

    #: The figure's size in inches; at ``dpi`` it is the CSS size (360 x 440 px at 100 dpi), beside
    #: the controls, so that both fit a 1280 x 800 window.
    figsize = (3.6, 4.4)

    #: Frames of the first Play ticks go to the page once the figure rests (App.prefetch_play).
    prefetch_play = True

    def __init__(self, interval: int = 50, dpi: int = 100, background: bool | None = None):
        import ipywidgets as W

        from ...data import load_gbot
        from ...errors import DataError

        super().__init__(background)
        self.dpi, self.interval = dpi, int(interval)
        try:
            self.scene, self.atlas, self.credit = load_gbot()
        except DataError as e:
            self.scene = None
            self.widget = W.HTML(f"<i>gBot is not available here: {e}</i>")
            return
        names = list(self.scene.animations)
        self.animation = W.Dropdown(options=names, value="walk" if "walk" in names else names[0], description="animation")
        self.time = W.FloatSlider(value=0.0, min=0.0, max=1.0, step=0.02, description="t (s)", readout_format=".2f")
        self.player = Player(self, self._advance, self.interval)
        self.player.moves(self.time)
        self.play = self.player.play
        self.image = self.figure_widget()
        self.player.drive(self.image)
        self.live: LiveFigure | None = None
        self._bounds: dict = {}  # animation -> (lo, hi) of gBot over it
        self._images: list = []  # gBot's images, drawn again frame after frame (draw_gbot)
        self.credit_html = W.HTML(f"<small>{self.credit}</small>")
        self.on(self.animation, self._on_anim)
        self.on(self.time)
        controls = W.VBox([self.play, self.animation, self.time, self.credit_html],
                          layout=W.Layout(width="330px", flex="0 0 auto"))
        self.widget = W.HBox([controls, self.image], layout=W.Layout(align_items="flex-start"))
        self._on_anim(None)
        self.start()

    def draw(self) -> None:
        from ..figure import title_text
        from ..sprites import draw_gbot, gbot_bounds, gbot_pose, gbot_title, set_gbot_view

        if self.live is None:
            self.live = LiveFigure(self._canvas(), dpi=self.dpi * self.scale)
        with self.lock:
            anim, t, length = self.animation.value, self.time.value, self.time.max
            tick = self.player.value
            coming = self.player.upcoming(t, lambda t, dt: _looped(t, dt, length))
        if anim not in self._bounds:  # one view for the whole animation: frames do not move it
            self._bounds[anim] = gbot_bounds(self.scene, anim)
        (ax,) = self.live.fig.axes

        def frame(t):
            def draw():
                posed, K = gbot_pose(self.scene, anim, t)
                set_gbot_view(ax, *self._bounds[anim])
                draw_gbot(ax, self.scene, self.atlas, posed, K, images=self._images)
                title_text(ax, gbot_title(anim, t), fontsize=9)
            return (anim, round(t, 9)), draw

        key, draw = frame(t)
        self.show_live(self.image, self.live, draw, key=key, tick=tick, ahead=[frame(n) for n in coming])

    def _canvas(self):
        """The figure and its empty axes (the frames draw gBot and its title, and set the animation's limits)."""
        from ..figure import Figure

        fig = Figure(figsize=self.figsize)
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.93)
        fig.subplots().set(xticks=[], yticks=[], aspect="equal")
        return fig

    def _on_anim(self, _change) -> None:
        length = self.scene.animations[self.animation.value].length
        with self.quiet(self.time):
            self.time.max = length
            self.time.step = length / 50
            self.time.value = 0.0

    def _advance(self, seconds: float, ticks: int) -> None:
        with self.quiet(self.time):
            self.time.value = _looped(self.time.value, seconds, self.time.max)


def gbot_app(background: bool | None = None) -> GBotApp:
    """The gBot cut-out with its Godot animations (a notice instead when the data is not available)."""
    return GBotApp(background=background)
