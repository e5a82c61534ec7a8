"""Interactive app of chapter 01: a sprite player.

A keyframe controller chooses the cell; the app draws the plane (rasterized through the shader line
``uv * scale + offset``) next to the sheet with the chosen cell's UV rectangle, and under the plane the
controller's timeline: the keyframes as boxes along ``t``, the playhead's box filled and a line at ``t``
(so that ``current`` stepping while ``t`` glides is seen). Controls: a Play that calls
``controller.update(dt)`` on every tick, a frame slider (moves the playhead to the start of a frame,
and follows it while playing), a mode dropdown and a rate slider (negative plays backwards). The
figure is drawn by the page in a live JupyterLab and is a PNG elsewhere (see
:mod:`coursekit.viz.widgets.base`); while playing, the frames of the next ticks go with each frame.
"""

from __future__ import annotations

import copy

import numpy as np

from ...animation import MODES, KeyframeController
from .base import App, Player
from .live import LiveFigure

__all__ = ["SpritePlayer", "sprite_player", "sprite_player_figure"]


def sprite_player_figure(asset, frames, controller: KeyframeController, origin: str = "bottom-left"):
    """The player's figure: the plane showing the current cell, the controller's timeline with its playhead,
    and the sheet with that cell's UV rectangle."""
    fig = _sprite_player_canvas(asset, origin, controller.durations)
    _draw_sprite_player(fig.axes, asset, frames, controller, origin)
    return fig


def _sprite_player_canvas(asset, origin: str, durations):
    """The figure with what stays while the sprite plays: the plane's empty axes, the keyframes along the
    timeline, and the whole sheet with its grid."""
    from ..figure import Figure
    from ..sprites import draw_keyframe_timeline, draw_sheet_grid

    fig = Figure(figsize=(8.4, 4.3))
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 1.3), height_ratios=(1, 0.075), left=0.06, right=0.98,
                            bottom=0.115, top=0.92, wspace=0.25, hspace=0.42)
    a0 = fig.add_subplot(grid[0, 0])
    a1 = fig.add_subplot(grid[:, 1])
    a2 = fig.add_subplot(grid[1, 0])
    a0.set(xlim=(-0.05, 1.05), ylim=(-0.05, 1.05), xlabel="u", ylabel="v", aspect="equal")  # as imshow makes it
    draw_sheet_grid(a1, asset.image, asset.sheet, origin, numbers=asset.sheet.count <= 36,
                    credit=getattr(asset, "credit", ""))
    draw_keyframe_timeline(a2, durations)
    return fig


def _draw_sprite_player(axes, asset, frames, controller: KeyframeController, origin: str) -> None:
    """What the playhead adds: the plane showing its keyframe's cell, the cell's UV rectangle, the titles,
    and the playhead on the timeline."""
    from ..affine_image import draw_affine_image
    from ..figure import title_text
    from ..sprites import draw_playhead, draw_sheet_cell, sheet_cell_title

    a0, a1, a2 = axes
    current = controller.current
    cell = frames[current]
    draw_affine_image(a0, asset.sheet.plane_image(asset.image, cell), extent=(0, 1, 0, 1))
    title_text(a0, f"plane: keyframe {current} -> cell {cell}", fontsize=10)
    draw_sheet_cell(a1, asset.sheet, cell, origin)
    title_text(a1, sheet_cell_title(asset.sheet, cell, origin), fontsize=10)
    draw_playhead(a2, controller.durations, current, controller.time, controller.direction)


def _updated(controller: KeyframeController, dt: float) -> KeyframeController:
    """A copy of ``controller`` one ``update(dt)`` on (the Play's next tick; ``controller`` is unchanged)."""
    return copy.copy(controller).update(dt)


def _state_key(c: KeyframeController, origin: str) -> tuple:
    """What a frame of the player shows, as a key: the keyframe, the playhead's time and direction, the origin."""
    return c.current, round(c.time, 9), c.direction, origin


class SpritePlayer(App):
    """Play a sprite sequence with a keyframe controller.

    Parameters
    ----------
    asset : SheetAsset, optional
        Default: the built-in walk cycle.
    frames : sequence of int, optional
        Cells of the sequence (default: the asset's first sequence).
    durations : float or sequence of float
        Seconds per keyframe.
    interval : int
        Milliseconds between Play ticks; each tick is ``update(interval / 1000)``. 50 (20 frames a
        second) fits a frame's draw, about 30 ms (:class:`~coursekit.viz.widgets.live.LiveFigure`).

    Attributes
    ----------
    controller : KeyframeController
    player : Player
        Its ``play`` is the ``ipywidgets.Play``.
    play, frame, mode, rate : ipywidgets
    image : ipywidgets.Image
    widget : ipywidgets.VBox
    """

    #: Frames of the first Play ticks go to the page once the figure rests (App.prefetch_play).
    prefetch_play = True

    def __init__(self, asset=None, frames=None, durations=0.1, interval: int = 50, dpi: int = 66,
                 background: bool | None = None):
        import ipywidgets as W

        from ...data import walk_cycle_sheet

        super().__init__(background)
        self.asset = walk_cycle_sheet() if asset is None else asset
        if frames is None:
            frames = next(iter(self.asset.sequences.values())) if self.asset.sequences else range(self.asset.sheet.count)
        self.frames = [int(f) for f in frames]
        d = np.broadcast_to(np.asarray(durations, dtype=float), (len(self.frames),))
        self.controller = KeyframeController(d.tolist(), "loop")
        self.interval = int(interval)
        self.dpi = dpi
        self.player = Player(self, interval=self.interval, update=lambda dt: self.controller.update(dt))
        self.play = self.player.play
        self.frame = W.IntSlider(value=0, min=0, max=len(self.frames) - 1, description="keyframe")
        # set after the Play is made, so that the widgets are created (and stored in the executed
        # notebook's widget state) in the order of the layout
        self.player.follow = self.frame
        self.mode = W.Dropdown(options=list(MODES), value="loop", description="mode")
        self.rate = W.FloatSlider(value=1.0, min=-3.0, max=3.0, step=0.25, description="rate")
        self.origin = W.Dropdown(options=["bottom-left", "top-left"], value="bottom-left", description="v origin")
        self.readout = W.HTML()
        self.image = self.figure_widget()
        self.player.drive(self.image)
        self.live: LiveFigure | None = None  # made by the first draw, again when the v origin changes
        self._live_origin = ""
        self.on(self.frame, lambda ch: self.controller.seek_keyframe(int(ch["new"])))
        self.on(self.mode, lambda ch: setattr(self.controller, "mode", ch["new"]))
        self.on(self.rate, self._on_rate)
        self.on(self.origin)
        self.widget = W.VBox([W.HBox([self.play, self.frame, self.mode]), W.HBox([self.rate, self.origin]),
                              self.readout, self.image])
        self.start()

    def step(self, dt: float, times: int = 1) -> None:
        """Advance the controller ``times`` times by ``dt`` seconds (times the rate) and redraw (:meth:`Player.step`)."""
        self.player.step(dt, times)

    def _on_rate(self, change):
        self.controller.rate = change["new"]
        return False  # the rate matters from the next tick on

    def draw(self) -> None:
        with self.lock:  # the playhead as it is now; ticks may move it on while the figure draws
            c = copy.copy(self.controller)
            origin = self.origin.value
            tick = self.player.value
            coming = self.player.upcoming(c, _updated)
        cell = self.frames[c.current]
        off = self.asset.sheet.uv_offset(cell, origin)
        if self.live is None or self._live_origin != origin:  # the sheet's axes flip: a new background
            self.live = LiveFigure(_sprite_player_canvas(self.asset, origin, c.durations), dpi=self.dpi * self.scale)
            self._live_origin = origin
        axes = self.live.fig.axes

        def frame(c):
            return lambda: _draw_sprite_player(axes, self.asset, self.frames, c, origin)

        self.show_live(self.image, self.live, frame(c), key=_state_key(c, origin), tick=tick,
                       ahead=[(_state_key(n, origin), frame(n)) for n in coming])
        if not self.player.due():
            return  # while playing, the slider and readout a few times a second (the figure every tick)
        self.player.show_playhead(c.current)  # with the figure and the readout, never a tick ahead of them
        self.readout.value = (
            f"<code>t = {c.time:.3f} s &nbsp; current = {c.current} &nbsp; param = {c.param:.2f} &nbsp; "
            f"cell = {cell} &nbsp; uvOffset = ({off[0]:.4f}, {off[1]:.4f}) &nbsp; uvScale = "
            f"({self.asset.sheet.uv_scale[0]:.4f}, {self.asset.sheet.uv_scale[1]:.4f})</code>"
        )


def sprite_player(asset=None, frames=None, durations=0.1, interval: int = 50,
                  background: bool | None = None) -> SpritePlayer:
    """Chapter 01's app: Play, a keyframe slider, a mode dropdown and a rate driving a sprite sheet.

    Returns
    -------
    SpritePlayer
        Display it as the last expression of a cell.
    """
    return SpritePlayer(asset, frames, durations, interval, background=background)
