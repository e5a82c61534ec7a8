r"""An artist that draws another artist's pixels, rasterized once: a legend over a widget's moving curves for free.

A legend drawn into a :class:`~coursekit.viz.widgets.live.LiveFigure`'s background would sit *under*
the frame's artists (the moving line of the current time crosses it); drawn in every frame it costs
its layout (packing its texts and handles) and its texts, 10-40 ms. It looks the same in every
frame, so :class:`CachedPixels` rasterizes it once on transparent pixels and then copies those over
whatever the frame drew (``draw_image``, well under a millisecond).

The copy is the same as drawing the artist there (to rounding): Agg blends with Porter and Duff's
*over*, which is associative, so :math:`A` over :math:`(B` over :math:`C)` drawn directly and
:math:`(A` over :math:`B)` over :math:`C`, with :math:`(A` over :math:`B)` the cached pixels drawn
on transparent ones, agree.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from matplotlib.artist import Artist

__all__ = ["CachedPixels"]

_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class CachedPixels(Artist):
    """Draw ``artist``'s pixels, rasterized on the first draw at each resolution, and copied after that.

    ``artist`` itself is made invisible (so its axes do not draw it a second time) and must look
    the same at every draw: what it shows, and where, fixed for as long as it is used this way. A
    renderer other than Agg (a PDF, an SVG) gets the artist drawn as usual.

    Parameters
    ----------
    artist : matplotlib.artist.Artist
        E.g. ``ax.legend(...)``.

    Examples
    --------
    >>> from coursekit.viz.figure import Figure
    >>> ax = Figure().subplots()
    >>> _ = ax.plot([0, 1], label="a")
    >>> pixels = ax.add_artist(CachedPixels(ax.legend()))
    """

    def __init__(self, artist: Artist):
        super().__init__()
        self.artist = artist
        artist.set_visible(False)
        self.set_zorder(artist.get_zorder())

    def draw(self, renderer):
        if not self.get_visible():
            return
        a = self.artist
        # Agg, and a renderer that records images for the page (coursekit.viz.widgets.canvas.Recorder),
        # get the cached pixels; any other (a PDF, an SVG) gets the artist itself
        if type(renderer).__name__ != "RendererAgg" and not getattr(renderer, "takes_cached_pixels", False):
            a.set_visible(True)
            try:
                a.draw(renderer)
            finally:
                a.set_visible(False)
            return
        key = (renderer.dpi, int(renderer.width), int(renderer.height))
        store = _cache.setdefault(a, {})
        if key not in store:
            store.clear()
            store[key] = _rasterize(a, renderer)
        pixels, x, y = store[key]
        if pixels is not None:
            gc = renderer.new_gc()
            renderer.draw_image(gc, x, y, pixels)
            gc.restore()
        self.stale = False


def _rasterize(artist: Artist, renderer):
    """``artist`` drawn on transparent pixels the size of ``renderer``'s: ``(pixels, x, y)``, cropped to what it covers.

    ``pixels`` has the bottom row first and ``(x, y)`` is its lower left corner, y up from the
    canvas's bottom: what ``draw_image`` takes.
    """
    from matplotlib.backends.backend_agg import RendererAgg

    width, height = int(renderer.width), int(renderer.height)
    scratch = RendererAgg(width, height, renderer.dpi)
    artist.set_visible(True)
    try:
        artist.draw(scratch)
    finally:
        artist.set_visible(False)
    rgba = np.asarray(scratch.buffer_rgba())
    alpha = rgba[..., 3]
    rows, cols = np.flatnonzero(alpha.any(axis=1)), np.flatnonzero(alpha.any(axis=0))
    if not len(rows):
        return None, 0, 0
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    pixels = np.ascontiguousarray(rgba[r0:r1, c0:c1][::-1])
    return pixels, math.floor(c0), height - r1
