r"""Text in a widget's frames at a fraction of Agg's cost: each glyph is rasterized once and its pixels reused.

matplotlib's Agg backend draws a string glyph by glyph: for every glyph it sets the font's size and
a transform that carries the glyph's position to 1/64 pixel, has FreeType rasterize it, and blends
the bitmap in. At a widget's resolution that is about 0.25 ms a glyph, 20 ms for a two-line title,
every time the string is drawn, although a widget's frames draw the same few dozen glyphs over
and over (digits, the letters of a title, joint names).

:func:`cache_glyphs` gives one Agg renderer a ``draw_text`` that keeps every glyph bitmap it
rasterized, keyed by what decides its pixels: the font file, size and resolution, the glyph, the
rotation, the hinting and antialiasing, and the glyph's position modulo one pixel (in FreeType's
1/64 units). FreeType translates an outline after hinting, so a glyph whose position differs by
whole pixels has the same bitmap, shifted: with the position :math:`p = 64 P + f` (:math:`0 \le f < 64`)

.. math:: \mathrm{bitmap}(p) = \mathrm{bitmap}(f)\ \text{moved by}\ P\ \text{pixels},

and the text drawn from the cache is the one Agg draws, pixel for pixel (the tests compare them).
The layout of each string (glyphs and their offsets) is kept too. Mathtext is drawn by Agg as usual.
"""

from __future__ import annotations

import math
import types

import numpy as np

__all__ = ["cache_glyphs"]

#: Glyph bitmaps kept (all renderers together); past it the cache starts again (a few MB at most).
MAX_GLYPHS = 20000
#: String layouts kept.
MAX_LAYOUTS = 4000

_glyphs: dict = {}
_layouts: dict = {}


def _supported() -> bool:
    from matplotlib.ft2font import FT2Font

    return all(hasattr(FT2Font, name) for name in ("_layout", "_render_glyph", "_set_transform"))


def cache_glyphs(canvas):
    """Make the Agg renderer of ``canvas`` draw text from cached glyph bitmaps; returns that renderer.

    The renderer is the one ``canvas.get_renderer()`` returns now; a canvas makes a new renderer when
    its figure's size or resolution changes, which then draws text the usual way (as fast as
    before, and the same). With a matplotlib whose Agg text path this does not know, nothing changes.

    Parameters
    ----------
    canvas : matplotlib.backends.backend_agg.FigureCanvasAgg

    Returns
    -------
    matplotlib.backends.backend_agg.RendererAgg
    """
    from matplotlib.backends.backend_agg import RendererAgg

    renderer = canvas.get_renderer()
    if isinstance(renderer, RendererAgg) and _supported():
        # an attribute of this renderer only: Text.draw calls renderer.draw_text
        renderer.draw_text = types.MethodType(_draw_text, renderer)
    return renderer


def _draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
    """``RendererAgg.draw_text`` with glyph bitmaps and layouts from the caches."""
    from matplotlib.backends.backend_agg import RendererAgg, get_hinting_flag
    from matplotlib.ft2font import RenderMode

    if ismath:
        return RendererAgg.draw_text(self, gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
    font = self._prepare_font(prop)
    flags = get_hinting_flag()
    features = mtext.get_fontfeatures() if mtext is not None else None
    language = mtext.get_language() if mtext is not None else None
    size = prop.get_size_in_points()
    # matplotlib gives each thread its own fonts (FreeType objects are not thread safe), and a layout's
    # glyphs name the fonts that render them: a layout is kept for the font object that made it
    key = (id(font), size, self.dpi, s, flags, repr(features), repr(language))
    kept = _layouts.get(key)
    if kept is not None and kept[0] is font:  # the font itself, not a later one at the same address
        items = kept[1]
    else:
        items = font._layout(s, flags=flags, features=features, language=language)
        if len(_layouts) >= MAX_LAYOUTS:
            _layouts.clear()
        _layouts[key] = (font, items)
    cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    # the transform Agg sets for text (no slant, no stretch), in FreeType's 16.16 units
    matrix = (0x10000 * np.array([[cos, -sin], [sin, cos]])).round().astype(int)
    mkey = tuple(matrix.ravel().tolist())
    antialiased = gc.get_antialiased()
    mode = RenderMode.NORMAL if antialiased else RenderMode.MONO
    height = self.height
    draw = self._renderer.draw_text_image
    for item in items:
        dx, dy = item.x, item.y  # dy is upwards
        px = round(0x40 * (x + dx * cos - dy * sin))
        py = round(0x40 * (height - y + dx * sin + dy * cos))  # FreeType's y is upwards
        ft = item.ft_object
        gkey = (ft.fname, getattr(ft, "face_index", 0), size, self.dpi, item.glyph_index, mkey, px & 63, py & 63,
                flags, antialiased)
        hit = _glyphs.get(gkey)
        if hit is None:
            ft.set_size(size, self.dpi)
            ft._set_transform(matrix, [px & 63, py & 63])
            bitmap = ft._render_glyph(item.glyph_index, flags, mode)
            buffer = np.array(bitmap.buffer)  # a copy: the font reuses its bitmap for the next glyph
            if not antialiased:
                buffer *= 0xff
            hit = (buffer, bitmap.left, bitmap.top)
            if len(_glyphs) >= MAX_GLYPHS:
                _glyphs.clear()
            _glyphs[gkey] = hit
        buffer, left, top = hit
        # draw_text_image's y is downwards and names the bitmap's bottom side
        draw(buffer, left + (px >> 6), int(height) - (top + (py >> 6)) + buffer.shape[0], 0, gc)
