"""Interactive apps of chapter 02: the cut-out puppet, and the Godot gBot rig when its data is available.

:func:`puppet_app`: while the Play widget runs, every tick updates all of the rig's keyframe
controllers (one per animated part, one for the skeleton): the parts' sprites change cells on their
own clocks while the skeleton moves through its 4 key poses, interpolated as chosen (Catmull-Rom,
linear or step). The right panel plots one joint channel over the loop for all three, with the
current pose marked. :func:`gbot_app`: an animation dropdown and a time slider for gBot.
"""

from __future__ import annotations

import io

import numpy as np

__all__ = ["PuppetApp", "puppet_app", "puppet_figure", "GBotApp", "gbot_app"]


def _png(fig, dpi: int) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def puppet_figure(rig, channel: tuple[str, str] = ("leg_front", "angle")):
    """The rig now, and one channel of one joint over the key-pose loop for the three interpolations."""
    from matplotlib.figure import Figure

    from ...animation import sample_keys
    from ...cutout import CHANNELS
    from ..sprites import show_rig

    fig = Figure(figsize=(8.6, 4.2))
    fig.subplots_adjust(left=0.03, right=0.98, bottom=0.12, top=0.9, wspace=0.15)
    a0, a1 = fig.subplots(1, 2, gridspec_kw=dict(width_ratios=(1, 1.4)))
    show_rig(rig, ax=a0)
    a0.set_xlim(-70, 70)
    a0.set_ylim(-5, 225)
    j, c = rig.hierarchy.index(channel[0]), CHANNELS.index(channel[1])
    k = rig.key_poses.shape[0]
    s = np.linspace(0, k, 161)
    for method, style in (("catmull-rom", "-"), ("linear", "--"), ("step", ":")):
        a1.plot(s, sample_keys(rig.key_poses[:, j, c], s, method), style, lw=2 if method == rig.interpolation else 1,
                label=method)
    a1.plot(np.arange(k + 1), np.append(rig.key_poses[:, j, c], rig.key_poses[0, j, c]), "o", color="crimson")
    sp = rig.pose_parameter
    a1.axvline(sp, color="0.4", lw=1)
    a1.plot([sp], [rig.local_channels()[j, c]], "s", color="k")
    a1.set_xlabel("key parameter s = current + param (skeleton controller)")
    a1.set_ylabel(f"{channel[0]} {channel[1]}")
    a1.legend(fontsize=8, loc="upper right")
    a1.set_title(f"{rig.controller_count} keyframe controllers: skeleton + {rig.controller_count - 1} animated parts",
                 fontsize=9)
    return fig


class PuppetApp:
    """Play the cut-out puppet.

    Attributes
    ----------
    rig : CutoutRig
    play, time, interpolation, rate : ipywidgets
    image : ipywidgets.Image
    widget : ipywidgets.VBox
    """

    def __init__(self, rig=None, interval: int = 80, dpi: int = 66):
        import ipywidgets as W

        from ...data import puppet

        self.rig = puppet() if rig is None else rig
        self.interval = int(interval)
        self.dpi = dpi
        total = self.rig.skeleton_controller.total_duration
        self.play = W.Play(value=0, min=0, max=10**9, step=1, interval=self.interval, description="play")
        self.time = W.FloatSlider(value=0.0, min=0.0, max=total, step=total / 100, description="skeleton t",
                                  readout_format=".2f")
        self.interpolation = W.Dropdown(options=["catmull-rom", "linear", "step"], value=self.rig.interpolation,
                                        description="pose to pose", style={"description_width": "initial"})
        self.rate = W.FloatSlider(value=1.0, min=-2.0, max=2.0, step=0.25, description="rate")
        self.readout = W.HTML()
        self.image = W.Image(format="png")
        self._last_tick = 0
        self._following = False
        self.play.observe(self._on_tick, names="value")
        self.time.observe(self._on_time, names="value")
        self.interpolation.observe(self._on_interp, names="value")
        self.rate.observe(self._on_rate, names="value")
        self.widget = W.VBox([W.HBox([self.play, self.time]), W.HBox([self.interpolation, self.rate]),
                              self.readout, self.image])
        self.redraw()

    def step(self, dt: float, times: int = 1) -> None:
        """Advance every controller of the rig ``times`` times by ``dt`` seconds and redraw."""
        for _ in range(int(times)):
            self.rig.update(dt)
        self._following = True
        try:
            self.time.value = self.rig.skeleton_controller.time
        finally:
            self._following = False
        self.redraw()

    def redraw(self) -> None:
        fig = puppet_figure(self.rig)
        self.image.value = _png(fig, self.dpi)
        sc = self.rig.skeleton_controller
        parts = ", ".join(f"{n}: cell {self.rig.part_frames()[i]}" for i, n in enumerate(p.name for p in self.rig.parts)
                          if n in self.rig.part_controllers)
        self.readout.value = (f"<code>skeleton: key pose {sc.current}, param {sc.param:.2f} &nbsp;|&nbsp; {parts}</code>")

    def _on_tick(self, change) -> None:
        ticks = change["new"] - self._last_tick
        self._last_tick = change["new"]
        if ticks > 0:
            # one update per tick, as a game loop does (so k ticks of 0.1 s land exactly on 0.1 s frames)
            self.step(self.interval / 1000.0, ticks)

    def _on_time(self, change) -> None:
        if self._following:
            return
        self.rig.skeleton_controller.seek(change["new"])
        self.redraw()

    def _on_interp(self, change) -> None:
        self.rig.interpolation = change["new"]
        self.redraw()

    def _on_rate(self, change) -> None:
        for c in self.rig.controllers:
            c.rate = change["new"]

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def puppet_app(rig=None) -> PuppetApp:
    """Chapter 02's app: the cut-out puppet with Play, a skeleton time slider, the interpolation and a rate."""
    return PuppetApp(rig)


class GBotApp:
    """gBot from Godot's Skeleton2D demo: pick an animation, scrub or play its time."""

    def __init__(self, interval: int = 100, dpi: int = 60):
        import ipywidgets as W

        from ...data import load_gbot
        from ...errors import DataError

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
        self.play = W.Play(value=0, min=0, max=10**9, step=1, interval=self.interval, description="play")
        self.image = W.Image(format="png")
        self.credit_html = W.HTML(f"<small>{self.credit}</small>")
        self._last_tick = 0
        self.animation.observe(self._on_anim, names="value")
        self.time.observe(lambda _c: self.redraw(), names="value")
        self.play.observe(self._on_tick, names="value")
        self.widget = W.VBox([W.HBox([self.play, self.animation, self.time]), self.image, self.credit_html])
        self._on_anim(None)

    def redraw(self) -> None:
        from matplotlib.figure import Figure

        from ..sprites import show_gbot

        fig = Figure(figsize=(3.6, 4.4))
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.93)
        show_gbot(self.scene, self.atlas, self.animation.value, self.time.value, ax=fig.subplots())
        self.image.value = _png(fig, self.dpi)

    def _on_anim(self, _change) -> None:
        length = self.scene.animations[self.animation.value].length
        self.time.max = length
        self.time.step = length / 50
        self.time.value = 0.0
        self.redraw()

    def _on_tick(self, change) -> None:
        ticks = change["new"] - self._last_tick
        self._last_tick = change["new"]
        if ticks > 0:
            t = (self.time.value + ticks * self.interval / 1000.0) % self.time.max
            self.time.value = t

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def gbot_app() -> GBotApp:
    """The gBot cut-out with its Godot animations (a notice instead when the data is not available)."""
    return GBotApp()
