r"""A matplotlib figure that a widget redraws in tens of milliseconds: what changes is drawn over a cached background.

Making a figure from scratch for every slider step costs 200-600 ms: the axes, their ticks and tick
labels, the layout engine's pass over every text, a full rasterization and a PNG. Most of that does
not change between two steps. :class:`LiveFigure` keeps one figure for the life of an app and splits
each frame in two, the way matplotlib's animation module does (*blitting*):

- the **background**: everything the figure holds before the first frame (axes, ticks, labels,
  titles, anything drawn once), rasterized once, with the layout engine's result then frozen;
- the **frame's artists**: whatever :meth:`LiveFigure.frame`'s ``draw`` adds to the axes. They are
  found by comparing each axes' children before and after ``draw``, so a chart's own drawing helpers
  (``draw_skeleton``, ``ax.plot``, ``ax.bar``, ``ax.text``) are reused as they are. Before the next frame they are
  removed again.

A frame restores the background's pixels, draws only the new artists over them (in z-order), and
encodes the pixels as a PNG at a low compression level. If ``draw`` changed anything the background
shows (axis limits, a title's text, tick positions or labels, a 3D view angle), the figure notices
from a cheap signature of those, and redraws the background once (it is still a single figure, no
new ticks or axes are made).

The frame's artists are drawn on top of the background, so a static artist that must cover a
changing one (a legend over a moving curve) should be drawn in the frame too.
"""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from ..figure import image_png
from .glyphs import cache_glyphs

__all__ = ["LiveFigure", "RecordingError"]

_serial = itertools.count()


class RecordingError(RuntimeError):
    """A renderer given to :meth:`LiveFigure.record` could not draw one of the frame's artists.

    Raised from the renderer's own error (its ``__cause__``); the frame's ``draw`` ran, so the figure
    holds the frame's artists and :meth:`LiveFigure.frame` can draw them with Agg instead.
    """


def _signature(ax) -> tuple:
    """What an axes' background shows that a frame's drawing might change: limits, texts, ticks, view."""
    sig: list[Any] = [ax.get_position().bounds, ax.get_xlim(), ax.get_ylim(), ax.get_visible()]
    if hasattr(ax, "get_zlim"):
        sig += [ax.get_zlim(), getattr(ax, "elev", None), getattr(ax, "azim", None), getattr(ax, "roll", None)]
    for t in (ax.title, getattr(ax, "_left_title", None), getattr(ax, "_right_title", None)):
        if t is not None:
            sig.append(t.get_text())
    if not ax.axison:  # hidden axes draw no ticks or labels: formatting them would cost milliseconds for nothing
        return tuple(sig)
    for axis in (ax.xaxis, ax.yaxis):
        sig.append(axis.get_label_text())
        sig.append(_ticks(axis))
    return tuple(sig)


def _ticks(axis) -> tuple:
    """What decides an axis's major ticks and their labels, given its limits (in the signature already).

    Fixed ticks and labels (``set_xticks``, ``set_xticklabels``) by their values; any other locator or
    formatter by its type and settings (its ticks follow from the limits). Formatting the tick labels
    themselves costs 2-4 ms an axes: the signature is taken on every frame.
    """
    from matplotlib.ticker import FixedFormatter, FixedLocator

    loc, fmt = axis.get_major_locator(), axis.get_major_formatter()
    if isinstance(loc, FixedLocator):
        where: tuple = ("fixed", tuple(np.round(loc.locs, 12)), loc.nbins)
    else:
        where = (type(loc), _settings(loc))
    what = ("fixed", tuple(fmt.seq)) if isinstance(fmt, FixedFormatter) else (type(fmt), _settings(fmt))
    return where, what


#: A locator's or formatter's attributes that are its state as it last formatted (set from the ticks
#: it was given), not its settings: in the signature they would differ before and after a draw.
_DERIVED = frozenset({"axis", "locs", "_locs", "offset", "_offset", "orderOfMagnitude", "_orderOfMagnitude",
                      "format", "_format", "_sublabels"})


def _settings(obj) -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in vars(obj).items() if k not in _DERIVED))


class LiveFigure:
    """One matplotlib figure redrawn frame after frame: a cached background and the frame's own artists.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        With its axes and everything that stays the same from frame to frame already drawn into it.
    dpi : float
        Pixels per inch of the PNG (a widget's ``dpi * scale``).

    Attributes
    ----------
    full_draws : int
        Times the background was drawn (once at the start, again whenever a frame changed it to a
        state not among the :attr:`capacity` kept).
    restored : int
        Times a kept background was restored instead.
    frames : int
        Frames made.

    Examples
    --------
    >>> from coursekit.viz.figure import Figure
    >>> fig = Figure(figsize=(3, 2))
    >>> ax = fig.add_subplot()
    >>> _ = ax.set(xlim=(0, 1), ylim=(0, 1))
    >>> live = LiveFigure(fig, dpi=50)
    >>> png = live.frame(lambda: ax.plot([0, 1], [0, 0.5]))
    >>> png[:4] == b"\x89PNG"
    True
    """

    #: Backgrounds kept, one per signature (each is the figure's RGBA pixels, a few MB at 2x): a frame
    #: that brings the axes back to an earlier state (a title back to its old text, limits back to
    #: their old values) restores that background instead of drawing it again.
    capacity: int = 4

    def __init__(self, fig, dpi: float = 100.0):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.fig = fig
        self.dpi = float(dpi)
        fig.set_dpi(self.dpi)
        self.canvas = FigureCanvasAgg(fig)
        cache_glyphs(self.canvas)  # a frame's texts: the same pixels as Agg's, a fraction of the time
        self._lock = threading.Lock()
        self._artists: list = []
        self._background = None
        self._signature: tuple | None = None
        self._backgrounds: dict[tuple, Any] = {}
        self._keys: dict[tuple, str] = {}  # a name for each kept background, unique in the process
        #: The name of the background the last frame was drawn over (see :meth:`record`).
        self.background_key = ""
        self.full_draws = 0
        self.restored = 0
        self.frames = 0

    # -- the two kinds of drawing ------------------------------------------------------------------

    def _signatures(self) -> tuple:
        return tuple(_signature(ax) for ax in self.fig.axes)

    def _draw_background(self) -> None:
        signature = self._signatures()
        kept = self._backgrounds.pop(signature, None)
        if kept is not None:
            self._backgrounds[signature] = kept  # the most recently used last
            self._background, self._signature = kept, signature
            self.background_key = self._keys[signature]
            self.canvas.restore_region(kept)
            self.restored += 1
            return
        for a in self._artists:
            a.set_animated(True)  # a full draw skips animated artists: they are the frame's, not the background's
        self.canvas.draw()
        if self.full_draws == 0:
            # keep the layout engine's first result: later frames must not move the axes under the background
            self.fig.set_layout_engine("none")
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self._signature = self._signatures()
        self.full_draws += 1
        if len(self._backgrounds) >= max(1, self.capacity):
            oldest = next(iter(self._backgrounds))  # the least recently used
            del self._backgrounds[oldest]
            self._keys.pop(oldest, None)
        self._backgrounds[self._signature] = self._background
        # a process-wide serial: no other background, of this figure or another, ever has this name
        self.background_key = self._keys[self._signature] = f"bg{next(_serial)}"

    def _prepare(self, draw: Callable[[], Any] | None) -> None:
        """Swap the last frame's artists for ``draw``'s, and put the right background into the canvas."""
        for a in self._artists:
            a.remove()
        self._artists = []
        before = {id(ax): set(map(id, ax.get_children())) for ax in self.fig.axes}
        if draw is not None:
            draw()
        new = []
        for ax in self.fig.axes:
            old = before.get(id(ax), set())
            new += [c for c in ax.get_children() if id(c) not in old]
        self._artists = sorted(new, key=lambda a: a.get_zorder())  # stable: equal z-orders keep drawing order
        for a in self._artists:
            a.set_animated(True)
        if self._background is None or self._signatures() != self._signature:
            self._draw_background()
        else:
            self.canvas.restore_region(self._background)

    def _draw_artists(self, renderer) -> None:
        for a in self._artists:
            if hasattr(a, "do_3d_projection"):  # mplot3d's collections and patches project when drawn by their axes
                a.do_3d_projection()
            a.draw(renderer)
        self.frames += 1

    def frame(self, draw: Callable[[], Any] | None = None) -> bytes:
        """Remove the last frame's artists, run ``draw`` (which adds this frame's), and return the PNG.

        Parameters
        ----------
        draw : callable, optional
            Adds this frame's artists to the figure's axes (its return value is ignored). None redraws
            the background alone.

        Returns
        -------
        bytes
            A PNG of the whole figure.
        """
        with self._lock:
            self._prepare(draw)
            self._draw_artists(self.canvas.get_renderer())
            return self._png()

    def record(self, draw: Callable[[], Any] | None, renderer) -> None:
        """Make the frame as :meth:`frame` does, but draw its artists into ``renderer`` instead of Agg's.

        The background is still made by Agg: after this call :attr:`background_key` names it and
        :meth:`background_rgba` holds its pixels. The same artists, background and z-order as
        :meth:`frame`, for a renderer that records what is drawn
        (:class:`coursekit.viz.widgets.canvas.Recorder`).

        Raises
        ------
        RecordingError
            If ``renderer`` fails on one of the frame's artists (errors of ``draw`` itself propagate as they are).
        """
        with self._lock:
            self._prepare(draw)
            try:
                self._draw_artists(renderer)
            except Exception as exc:
                raise RecordingError(f"{type(renderer).__name__} could not draw this frame: {exc}") from exc

    def background_rgba(self) -> np.ndarray:
        """The pixels of the background named :attr:`background_key`: ``(h, w, 4)`` uint8, row 0 at the top."""
        return np.asarray(self._background)

    def _png(self) -> bytes:
        return image_png(np.asarray(self.canvas.buffer_rgba()))
