"""Figures to image bytes: the one way coursekit turns a matplotlib figure or a rendered frame into a PNG.

- :class:`Figure`: a ``matplotlib.figure.Figure`` made without pyplot that shows itself once in a
  notebook (``_repr_png_``), whether or not pyplot's inline backend is loaded;
- :func:`figure_png`: any matplotlib figure to PNG bytes (what every widget puts into its
  ``ipywidgets.Image``);
- :func:`image_png`: an ``(h, w, 3)`` or ``(h, w, 4)`` uint8 frame (an off-screen pyvista render) to PNG bytes;
- :func:`png_size`: the pixel size written in a PNG's header, so a widget can show the image at its
  natural size (see :mod:`coursekit.viz.widgets.base`).
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
from matplotlib.figure import Figure as _MplFigure
from matplotlib.text import Text

from ..errors import ShapeError

__all__ = ["Figure", "TitleText", "figure_png", "image_png", "png_size", "title_text", "PNG_SIGNATURE"]

#: The eight bytes every PNG file starts with.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class Figure(_MplFigure):
    """A matplotlib figure that shows itself in a notebook as a PNG.

    Figures made without pyplot have no display hook until pyplot's inline backend is loaded; this
    ``_repr_png_`` makes a returned figure display once, with or without pyplot. ``png_dpi`` and
    ``png_tight`` say how (a subclass may change them).
    """

    png_dpi: int = 100
    png_tight: bool = True

    def _repr_png_(self) -> bytes:
        return figure_png(self, dpi=self.png_dpi, tight=self.png_tight)


class TitleText(Text):
    """A text drawn where an axes' title is: the title's place, font, colour and alignment, as an artist of its own.

    A :class:`~coursekit.viz.widgets.live.LiveFigure` redraws its whole background when an axes'
    title changes; a title that changes on every frame is written with this instead (see
    :func:`title_text`). It takes the title's position when it draws, because the axes moves its
    title (up past top tick labels, a 3D panel's decorations) only in a full draw, and only a title
    that has text: where it must be moved, give the axes a transparent stand-in title of the same
    size (``ax.set_title(longest_text, alpha=0)``).
    """

    def __init__(self, ax, text: str, **kwargs):
        title = ax.title
        super().__init__(*title.get_position(), text, transform=title.get_transform(), ha=title.get_ha(),
                         va=title.get_va(), fontproperties=title.get_fontproperties(), color=title.get_color(),
                         clip_on=False)
        self._title = title
        self.update(kwargs)

    def draw(self, renderer):
        self.set_position(self._title.get_position())
        super().draw(renderer)


def title_text(ax, text: str, **kwargs) -> TitleText:
    """Write ``text`` where ``ax.set_title(text, **kwargs)`` would, as a :class:`TitleText` added to ``ax``; returns it."""
    return ax.add_artist(TitleText(ax, text, **kwargs))


def figure_png(fig: _MplFigure, dpi: int = 80, tight: bool = False) -> bytes:
    """Render a matplotlib figure to PNG bytes (for an ``ipywidgets.Image``, or a notebook's display).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        With or without a canvas; pyplot is not needed.
    dpi : int
        Pixels per inch: the image is ``figsize * dpi`` pixels (unless ``tight``).
    tight : bool
        Crop to the drawn content (``bbox_inches="tight"``); the size then depends on the content.

    Returns
    -------
    bytes
        A PNG file.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight" if tight else None)
    return buf.getvalue()


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def image_png(rgb, compress_level: int = 1) -> bytes:
    """Encode a frame ``(h, w, 3)`` or ``(h, w, 4)`` uint8 (an off-screen render, a canvas's ``buffer_rgba()``) as a PNG, fast.

    A widget shows each frame once and replaces it, so encoding time matters more than size: every
    row is written unfiltered (PNG filter type 0) and the whole image deflated once at
    ``compress_level`` (0-9), about 3x faster than Pillow's PNG writer (which tries a filter per row)
    for files some 15 % larger.

    Raises
    ------
    ShapeError
        If ``rgb`` is not an RGB or RGBA uint8 image.
    """
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8 or 0 in a.shape:
        raise ShapeError(f"image_png: expected an (h, w, 3) or (h, w, 4) uint8 image, got {a.dtype} {a.shape}")
    h, w, c = a.shape
    rows = np.empty((h, 1 + c * w), dtype=np.uint8)
    rows[:, 0] = 0  # filter type "None" on every row
    rows[:, 1:] = a.reshape(h, c * w)
    header = struct.pack(">IIBBBBB", w, h, 8, 6 if c == 4 else 2, 0, 0, 0)  # 8 bits a channel; colour type RGBA or RGB
    return (PNG_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(rows, int(compress_level)))
            + _chunk(b"IEND", b""))


def png_size(png: bytes) -> tuple[int, int]:
    """``(width, height)`` in pixels, read from the PNG's IHDR chunk (no decoding).

    Raises
    ------
    ShapeError
        If the bytes are not a PNG.
    """
    if len(png) < 24 or png[:8] != PNG_SIGNATURE or png[12:16] != b"IHDR":
        raise ShapeError(f"png_size: not a PNG (starts with {bytes(png[:8])!r}); pass the bytes of figure_png or image_png")
    w, h = struct.unpack(">II", png[16:24])
    return int(w), int(h)
