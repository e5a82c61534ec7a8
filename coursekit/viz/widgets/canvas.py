r"""A 2D figure drawn by the browser: the kernel records a frame's drawing as vector ops, a canvas replays them.

Rasterizing a frame with Agg and encoding it as a PNG costs a live app 20-60 ms of the kernel's time
on every frame, more than Play's 66 ms budget on a shared 2-core machine. Here the kernel sends what
to draw instead, and the page's ``<canvas>`` draws it (``canvas.js``):

- :class:`Recorder`, a matplotlib renderer, is handed the frame's artists exactly as
  :class:`~coursekit.viz.widgets.live.LiveFigure` would draw them with Agg (:meth:`LiveFigure.record`),
  and keeps what they draw as *ops*: paths (vertices in figure pixels, y down as Canvas 2D has it,
  and their codes), markers (the marker's path once and its offsets), images (an RGBA picture and the
  affine map of its pixel grid, or an already resampled bitmap), each with its style and clip. Text is
  drawn as its glyphs' outlines (:meth:`~matplotlib.backend_bases.RendererBase._draw_text_as_path`),
  the DejaVu shapes Agg rasterizes, unhinted. Paths are cleaned, snapped and simplified by
  matplotlib's own C code (:meth:`matplotlib.path.Path.cleaned`), as Agg does.
- :class:`CanvasView`, an anywidget, sends each frame as one message: a small JSON header (styles,
  clips, which background and pictures it uses) and three binary buffers (float32 vertices, uint8
  codes, an int32 table of ops). The background (the figure without the frame's artists, an Agg PNG)
  and each picture are sent once, named by a key; the page keeps the last few and asks for any it
  lacks (a reloaded page, a second view of the same widget).
- While a Play plays, each message also holds the frames of the ticks after the kernel's (recorded
  from the states the model will have, :meth:`~coursekit.viz.widgets.base.Player.upcoming`): the page
  shows each as its tick comes. Frames are kept by the state they draw, so a loop is recorded once,
  and a frame the page has is sent again by its id alone.
- Its ``value`` trait is a PNG *still* of the frame drawn by Agg, as an ``ipywidgets.Image``'s
  would be: what tests, stored notebooks and :meth:`~coursekit.viz.widgets.base.App.css_size` read.

A frame that cannot be recorded (an artist drawing something :class:`Recorder` does not know, such as
a Gouraud-shaded mesh or a hatch) is sent as an Agg PNG instead and counted in
:attr:`CanvasView.fallbacks`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import threading
from collections import OrderedDict
from pathlib import Path

import anywidget
import numpy as np
import traitlets
from matplotlib.backend_bases import GraphicsContextBase, RendererBase
from matplotlib.path import Path as MplPath

from ..figure import image_png
from .live import RecordingError

__all__ = ["CanvasView", "Frame", "NotRecordable", "Recorder", "record", "OP_PATH", "OP_MARKERS", "OP_IMAGE"]

#: Kinds of op (the first column of :attr:`Frame.table`).
OP_PATH, OP_MARKERS, OP_IMAGE = 0, 1, 2
#: Columns of the op table: kind, style, clip, first vertex, vertices, first offset, offsets, picture.
OP_COLUMNS = 8
#: Path codes as sent (matplotlib's CLOSEPOLY, 79, becomes 5 so that a code fits in a byte with room to spare).
_CODES = np.zeros(256, np.uint8)
_CODES[[1, 2, 3, 4, 79]] = [1, 2, 3, 4, 5]
_CAPS = {"butt": "butt", "round": "round", "projecting": "square"}


class NotRecordable(RecordingError):
    """An artist drew something :class:`Recorder` cannot express as canvas ops (the frame goes as a PNG)."""


class Frame:
    """One frame's ops, ready to send: a JSON-able header and the binary buffers it points into.

    Attributes
    ----------
    vertices : (n, 2) float32
        Every path's, marker's, clip path's and offset's points, in figure pixels from the top left corner
        (y down).
    codes : (n,) uint8
        The path code of each vertex (1 moveto, 2 lineto, 3 quadratic, 4 cubic, 5 close; 0 for offsets and
        image matrices).
    table : (m, 8) int32
        One row per op: kind, style, clip (-1 for none), first vertex, vertex count, first offset,
        offset count, picture (an index into :attr:`pictures`, -1 for none). An image's "first offset"
        is 1 for bilinear sampling, 0 for nearest; its three vertices are the columns of its canvas transform.
    styles : list of list
        ``[fill, stroke, width, dashes, cap, join, alpha]``: colours are ``[r, g, b, a]`` in 0..1 or None,
        ``width`` and ``dashes = [offset, [on, off, ...]]`` in pixels, ``alpha`` the whole op's (images).
    clips : list of list
        ``[rect, first vertex, vertex count]``: ``rect = [x, y, w, h]`` pixels or None, a path of 0 vertices for none.
    pictures : list of str
        Keys of the pictures the image ops draw.
    id : int
        Unique in the process: once a page has a frame, the kernel names it by its id.
    """

    def __init__(self, width: int, height: int, vertices, codes, table, styles, clips, pictures):
        self.id = next(_frame_ids)
        self._buffers: list[bytes] | None = None
        self.width, self.height = int(width), int(height)
        self.vertices = vertices
        self.codes = codes
        self.table = table
        self.styles = styles
        self.clips = clips
        self.pictures = pictures

    def header(self, background: str) -> dict:
        return {"id": self.id, "size": [self.width, self.height], "background": background,
                "styles": self.styles, "clips": self.clips, "pictures": self.pictures}

    def buffers(self) -> list[bytes]:
        if self._buffers is None:  # a frame kept by its state is sent again and again: its bytes once
            self._buffers = [self.vertices.astype("<f4").tobytes(), self.codes.tobytes(),
                             self.table.astype("<i4").tobytes()]
        return self._buffers


#: Frame ids, unique in the process (a page keeps frames by id).
_frame_ids = itertools.count(1)


class _Pictures:
    """PNGs of the pictures a recorder met, by key: a picture is hashed once per array object, encoded once per key."""

    def __init__(self, size: int = 512):
        self._by_id: OrderedDict = OrderedDict()  # id(array) -> (array, key)
        self.png: OrderedDict[str, bytes] = OrderedDict()
        self.size = size
        self._frame_lock = threading.Lock()

    def key(self, rgba, source=None) -> str:
        """The key of ``rgba`` (``(h, w, 4)`` uint8, row 0 at the top, or a callable that makes it).

        ``source`` is the array it is made from: while that array lives, its key is looked up, not computed.
        """
        holder = rgba if source is None else source
        with self._frame_lock:
            hit = self._by_id.get(id(holder))
            if hit is not None and hit[0] is holder:
                self._by_id.move_to_end(id(holder))
                return hit[1]
        data = np.ascontiguousarray(rgba() if callable(rgba) else rgba)
        key = "im" + hashlib.blake2b(data.tobytes() + repr(data.shape).encode(), digest_size=12).hexdigest()
        with self._frame_lock:
            if key not in self.png:
                self.png[key] = image_png(data)
            self.png.move_to_end(key)
            while len(self.png) > self.size:
                self.png.popitem(last=False)
            self._by_id[id(holder)] = (holder, key)  # holds the array: its id is not reused while it is here
            while len(self._by_id) > self.size:
                self._by_id.popitem(last=False)
        return key


_pictures = _Pictures()


class Recorder(RendererBase):
    """A matplotlib renderer that keeps what artists draw as canvas ops (see :class:`Frame`).

    Parameters
    ----------
    width, height : int
        The figure's size in pixels (its Agg canvas's).
    dpi : float
        Pixels per inch.
    measure : matplotlib.backends.backend_agg.RendererAgg, optional
        Measures text (so that texts are laid out exactly as in the Agg frame).
    """

    #: :class:`~coursekit.viz.cached_pixels.CachedPixels` may hand its cached pixels to this renderer.
    takes_cached_pixels = True

    def __init__(self, width: int, height: int, dpi: float, measure=None):
        super().__init__()
        self.width, self.height, self.dpi = int(width), int(height), float(dpi)
        self._measure = measure
        self._vertices: list[np.ndarray] = []
        self._codes: list[np.ndarray] = []
        self._n = 0
        self._rows: list[list[int]] = []
        self._styles: dict[str, int] = {}
        self._style_list: list = []
        self._clips: dict = {}
        self._clip_paths: dict = {}  # (id(path), affine) -> its digest (a frame's artists share one clip path)
        self._clip_list: list = []
        self._pictures: list[str] = []

    # -- what matplotlib asks of a renderer --------------------------------------------------------

    def get_canvas_width_height(self):
        return self.width, self.height

    def points_to_pixels(self, points):
        return points * self.dpi / 72.0

    def get_text_width_height_descent(self, s, prop, ismath):
        if self._measure is not None:
            return self._measure.get_text_width_height_descent(s, prop, ismath)
        return super().get_text_width_height_descent(s, prop, ismath)

    def option_image_nocomposite(self):
        return True  # each image is an op of its own (the page composites)

    def option_scale_image(self):
        return True  # an unsampled image and its transform, where matplotlib can give them

    def new_gc(self):
        return GraphicsContextBase()

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        """Draw ``s`` as its glyphs' outlines, each where Agg puts that glyph's bitmap.

        Agg lays a string out with hinted advances at its pixel size; the outlines come unhinted (the
        glyphs' true shapes), so a glyph's edges may differ from Agg's by a fraction of a pixel,
        never its place. Layouts and outlines are cached: a frame's texts cost a dictionary look-up
        each, and a new string its layout. ``(x, y)`` is the text's origin, y down (``flipy``).
        """
        if ismath or self._measure is None:
            self._draw_text_as_path(gc, x, y, s, prop, angle, ismath, mtext)
            return
        xy, codes = _text_outline(self._measure, s, prop, mtext)
        if not len(xy):
            return
        cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        # xy is (right, up) from the origin in pixels: rotate, and turn y down
        out = np.column_stack([x + xy[:, 0] * cos - xy[:, 1] * sin, y - (xy[:, 0] * sin + xy[:, 1] * cos)])
        gc.set_linewidth(0.0)
        style = self._style(gc, gc.get_rgb())
        clip = self._clip(gc)
        start, count = self._add(out, codes)
        self._rows.append([OP_PATH, style, clip, start, count, 0, 0, -1])

    def draw_gouraud_triangles(self, gc, triangles_array, colors_array, transform):
        raise NotRecordable("Gouraud-shaded triangles have no canvas op")

    # -- recording ---------------------------------------------------------------------------------

    def _add(self, xy: np.ndarray, codes: np.ndarray | None = None) -> tuple[int, int]:
        xy = np.asarray(xy, np.float32).reshape(-1, 2)
        start = self._n
        self._vertices.append(xy)
        self._codes.append(np.zeros(len(xy), np.uint8) if codes is None else codes)
        self._n += len(xy)
        return start, len(xy)

    def _down(self, xy: np.ndarray) -> np.ndarray:
        """Display pixels (y up from the bottom) to canvas pixels (y down from the top)."""
        out = np.array(xy, np.float64, copy=True).reshape(-1, 2)
        out[:, 1] = self.height - out[:, 1]
        return out

    def _cleaned(self, path, transform, **cleanup) -> tuple[np.ndarray, np.ndarray]:
        """``path`` through ``transform`` as Agg would draw it: canvas pixels ``(n, 2)`` and codes ``(n,)``."""
        cleaned = path.cleaned(transform=transform, remove_nans=True, curves=True, **cleanup)
        codes = np.asarray(cleaned.codes if cleaned.codes is not None else np.full(len(cleaned.vertices), 2), np.uint8)
        keep = codes != MplPath.STOP
        xy, codes = cleaned.vertices[keep], _CODES[codes[keep]]
        if len(codes) and codes[0] != 1:
            codes = codes.copy()
            codes[0] = 1  # a path starts with a move (cleaned() may start with a line after removing NaNs)
        return self._down(xy), codes

    def _path(self, path, transform, **cleanup) -> tuple[int, int]:
        return self._add(*self._cleaned(path, transform, **cleanup))

    def _check(self, gc) -> None:
        if gc.get_hatch() is not None:
            raise NotRecordable("hatched fills have no canvas op")
        if gc.get_sketch_params() is not None:
            raise NotRecordable("sketched paths have no canvas op")

    def _index(self, style: list) -> int:
        key = repr(style)  # a few microseconds; the list itself goes into the header
        index = self._styles.get(key)
        if index is None:
            index = self._styles[key] = len(self._style_list)
            self._style_list.append(style)
        return index

    def _style(self, gc, rgbFace) -> int:
        fill = None
        if rgbFace is not None:
            rgba = list(map(float, rgbFace))
            if len(rgba) == 3 or gc.get_forced_alpha():  # as Agg: the gc's alpha replaces the face's
                rgba = rgba[:3] + [float(gc.get_alpha())]
            fill = [round(c, 4) for c in rgba] if rgba[3] > 0 else None
        width = float(self.points_to_pixels(gc.get_linewidth()))
        color = [round(float(c), 4) for c in gc.get_rgb()]
        line = color if width > 0 and color[3] > 0 else None
        dashes = None
        offset, seq = gc.get_dashes()
        if line is not None and seq is not None and len(seq):
            dashes = [round(float(self.points_to_pixels(offset or 0.0)), 3),
                      [round(float(self.points_to_pixels(d)), 3) for d in seq]]
        return self._index([fill, line, round(width, 4), dashes, _CAPS.get(gc.get_capstyle(), "butt"),
                            gc.get_joinstyle(), 1.0])

    def _clip(self, gc) -> int:
        rect = gc.get_clip_rectangle()
        box = None
        if rect is not None:
            # Agg's clip box: whole pixels, rounded, y down
            x0, x1 = math.floor(rect.x0 + 0.5), math.floor(rect.x1 + 0.5)
            y0, y1 = math.floor(self.height - rect.y1 + 0.5), math.floor(self.height - rect.y0 + 0.5)
            box = [x0, y0, max(0, x1 - x0), max(0, y1 - y0)]
        clippath, affine = gc.get_clip_path()
        xy = codes = None
        digest = ""
        if clippath is not None:
            # the path object and its affine name it within a frame (the frame holds both alive)
            seen = (id(clippath), affine.get_matrix().tobytes())
            digest = self._clip_paths.get(seen, (None, ""))[1]
            if not digest:
                xy, codes = self._cleaned(clippath, affine)
                digest = hashlib.blake2b(xy.tobytes() + codes.tobytes(), digest_size=8).hexdigest()
                self._clip_paths[seen] = (clippath, digest)  # holds the path: its id is not reused this frame
        if box is None and not digest:
            return -1
        key = (None if box is None else tuple(box), digest)
        index = self._clips.get(key)
        if index is None:
            if digest and xy is None:
                xy, codes = self._cleaned(clippath, affine)
            start, count = self._add(xy, codes) if xy is not None else (0, 0)
            index = self._clips[key] = len(self._clip_list)
            self._clip_list.append([box, start, count])
        return index

    def draw_path(self, gc, path, transform, rgbFace=None):
        self._check(gc)
        style = self._style(gc, rgbFace)
        clip = self._clip(gc)
        width = float(self.points_to_pixels(gc.get_linewidth()))
        # Agg simplifies unfilled paths without a clip path; snapping follows the gc (None: only rectilinear paths)
        simplify = bool(path.should_simplify and rgbFace is None and gc.get_clip_path()[0] is None)
        start, count = self._path(path, transform, simplify=simplify, snap=gc.get_snap(), stroke_width=width)
        if count:
            self._rows.append([OP_PATH, style, clip, start, count, 0, 0, -1])

    def draw_markers(self, gc, marker_path, marker_trans, path, trans, rgbFace=None):
        self._check(gc)
        style = self._style(gc, rgbFace)
        clip = self._clip(gc)
        width = float(self.points_to_pixels(gc.get_linewidth()))
        shape, codes = self._cleaned(marker_path, marker_trans, snap=gc.get_snap(), stroke_width=width)
        if not len(shape):
            return
        shape[:, 1] -= self.height  # _cleaned's y down is about the canvas's top; a marker's is about its centre
        start, count = self._add(shape, codes)
        points = trans.transform(path.vertices)
        points = points[np.isfinite(points).all(axis=1)]
        # Agg puts each marker on a whole pixel (rounded, y down), so that every marker has the same pixels
        offsets = np.floor(self._down(points) + 0.5)
        ostart, ocount = self._add(offsets)
        self._rows.append([OP_MARKERS, style, clip, start, count, ostart, ocount, -1])

    def draw_image(self, gc, x, y, im, transform=None):
        r"""Record ``im`` (``(h, w, 4)`` uint8, row 0 at the *bottom*, as Agg's ``draw_image`` takes it).

        Without ``transform`` its lower left corner is at ``(x, y)`` display pixels; with one,
        ``transform`` maps the unit square (:math:`(0, 0)` the first row's first pixel's corner) to display pixels.
        """
        rgba = np.ascontiguousarray(np.asarray(im)[::-1])  # row 0 at the top, as a PNG and a canvas have it
        h, w = rgba.shape[:2]
        if transform is None:
            # display (x + c, y + h - r) for the picture's (c, r): canvas (x + c, H - y - h + r)
            m = np.array([[1.0, 0.0, x], [0.0, 1.0, self.height - y - h]])
            smooth = 0
        else:
            # unit square (u, v) with v = 1 - r / h: display T (c / w, 1 - r / h), then y down
            P = np.array([[1.0 / w, 0.0, 0.0], [0.0, -1.0 / h, 1.0], [0.0, 0.0, 1.0]])
            m = (np.diag([1.0, -1.0, 1.0]) @ transform.get_matrix() @ P)[:2] + np.array([[0, 0, 0], [0, 0, self.height]])
            smooth = 1
        self._image(gc, rgba, m, smooth, source=im if transform is not None else None)

    def draw_picture(self, gc, rgba: np.ndarray, matrix: np.ndarray, smooth: bool, source=None) -> None:
        r"""Record a picture drawn through an affine map, unresampled (for :class:`~coursekit.viz.affine_image.AffineImage`).

        Parameters
        ----------
        gc : matplotlib.backend_bases.GraphicsContextBase
            Its clip and alpha apply.
        rgba : (h, w, 4) uint8, or a callable returning it
            Row 0 at the top (a callable is called only for a picture not met before).
        matrix : (3, 3) float
            Maps the picture's pixel grid :math:`(c, \rho)` (column, row from the top, continuous) to
            display pixels (y up).
        smooth : bool
            Bilinear (True) or nearest (False) sampling.
        source : numpy.ndarray, optional
            The array ``rgba`` was made from, if it lives on (its key is then computed once).
        """
        m = (np.diag([1.0, -1.0, 1.0]) @ np.asarray(matrix, float))[:2] + np.array([[0, 0, 0], [0, 0, self.height]])
        self._image(gc, rgba, m, int(bool(smooth)), source=source)

    def _image(self, gc, rgba, m: np.ndarray, smooth: int, source=None) -> None:
        clip = self._clip(gc)
        alpha = gc.get_alpha()
        style = self._index([None, None, 0.0, None, "butt", "miter", round(1.0 if alpha is None else float(alpha), 4)])
        key = _pictures.key(rgba, source)
        self._pictures.append(key)
        # the canvas's setTransform(a, b, c, d, e, f): x' = a x + c y + e, y' = b x + d y + f
        start, _ = self._add(np.array([[m[0, 0], m[1, 0]], [m[0, 1], m[1, 1]], [m[0, 2], m[1, 2]]]))
        self._rows.append([OP_IMAGE, style, clip, start, 3, smooth, 0, len(self._pictures) - 1])

    def frame(self) -> Frame:
        """The ops recorded so far."""
        if self._vertices:
            vertices = np.concatenate(self._vertices).astype(np.float32)
            codes = np.concatenate(self._codes).astype(np.uint8)
        else:
            vertices, codes = np.zeros((0, 2), np.float32), np.zeros(0, np.uint8)
        table = np.array(self._rows, np.int32).reshape(-1, OP_COLUMNS)
        return Frame(self.width, self.height, vertices, codes, table, self._style_list, self._clip_list,
                     self._pictures)


#: Glyph outlines by (font file, face, glyph), at :data:`_OUTLINE_SIZE` pixels an em, y up; string outlines by layout.
_glyph_outlines: dict = {}
_string_outlines: OrderedDict = OrderedDict()
_OUTLINE_SIZE = 100.0
_STRINGS = 4000


def _glyph_outline(ft, glyph_index: int) -> tuple[np.ndarray, np.ndarray]:
    from matplotlib.font_manager import get_font
    from matplotlib.ft2font import LoadFlags

    key = (ft.fname, getattr(ft, "face_index", 0), glyph_index)
    hit = _glyph_outlines.get(key)
    if hit is None:
        font = get_font(ft.fname)  # this thread's FreeType face for the file (faces are not thread safe)
        font.set_size(_OUTLINE_SIZE, 72)
        font.load_glyph(glyph_index, flags=LoadFlags.NO_HINTING)
        verts, codes = font.get_path()
        hit = _glyph_outlines[key] = (np.asarray(verts, float), _CODES[np.asarray(codes, np.uint8)])
    return hit


def _text_outline(agg, s: str, prop, mtext) -> tuple[np.ndarray, np.ndarray]:
    """The outlines of ``s``'s glyphs where Agg's hinted layout puts them: ``(n, 2)`` pixels (right, up) and codes."""
    from matplotlib.backends.backend_agg import get_hinting_flag

    font = agg._prepare_font(prop)
    flags = get_hinting_flag()
    features = mtext.get_fontfeatures() if mtext is not None else None
    language = mtext.get_language() if mtext is not None else None
    size = float(prop.get_size_in_points()) * agg.dpi / 72.0
    key = (font.fname, size, s, flags, repr(features), repr(language))
    hit = _string_outlines.get(key)
    if hit is not None:
        return hit
    parts, codes = [], []
    k = size / _OUTLINE_SIZE
    for item in font._layout(s, flags=flags, features=features, language=language):
        verts, c = _glyph_outline(item.ft_object, item.glyph_index)
        if len(verts):
            parts.append(verts * k + (item.x, item.y))
            codes.append(c)
    hit = (np.concatenate(parts), np.concatenate(codes)) if parts else (np.zeros((0, 2)), np.zeros(0, np.uint8))
    _string_outlines[key] = hit
    while len(_string_outlines) > _STRINGS:
        _string_outlines.popitem(last=False)
    return hit


def record(live, draw) -> Frame:
    """Record the frame ``live.record(draw, ...)`` makes: its ops, over the background ``live.background_key`` names.

    Raises
    ------
    RecordingError
        If an artist draws something :class:`Recorder` cannot record.
    """
    agg = live.canvas.get_renderer()
    recorder = Recorder(agg.width, agg.height, agg.dpi, measure=agg)
    live.record(draw, recorder)
    return recorder.frame()


class CanvasView(anywidget.AnyWidget):
    """A ``<canvas>`` that draws a :class:`~coursekit.viz.widgets.live.LiveFigure`'s frames from their ops.

    The page shows ``value`` (a PNG still) until the first ops frame arrives, and then each frame's ops
    over its background. Its root element has class ``ck-view`` and an attribute ``data-ck-frame``,
    a counter increased after each frame is on the canvas.

    Attributes
    ----------
    value : bytes
        A PNG of a recent frame drawn by Agg (see :meth:`~coursekit.viz.widgets.base.App.show_live`).
    scale : float
        Canvas pixels per CSS pixel.
    fallbacks : int
        Frames sent as a PNG because they could not be recorded.
    frames : int
        Frames sent (ops or PNG).
    sent_bytes : int
        Bytes of the frame messages and images sent.
    last : Frame or None
        The last ops frame sent (None before the first, or after a fallback).
    last_background : str
        The key of the background :attr:`last` is drawn over.
    recordings : int
        Frames recorded (frames kept by their state and sent again are not recorded again).
    """

    _esm = Path(__file__).with_name("canvas.js")
    value = traitlets.Bytes(b"").tag(sync=True)
    scale = traitlets.Float(2.0).tag(sync=True)
    #: The Play whose value the page follows itself (:meth:`~coursekit.viz.widgets.base.Player.drive`): it
    #: shows the frame sent ahead for each tick as the tick comes, without waiting for the kernel.
    play = anywidget.WidgetTrait().tag(sync=True)

    #: Backgrounds and pictures the kernel keeps to send again to a page that asks for them.
    keep: int = 8
    #: Recorded frames kept by their key (:meth:`show`): a Play that loops, or comes back over the same
    #: states, sends them again without recording them again.
    recorded_kept: int = 256
    #: Frames sent lately that the page still keeps (its ``KEEP.frames`` is 160): they go by id.
    page_keeps: int = 96
    #: Frames ahead recorded for one message at most (15-30 ms each): the rest come with the next ones.
    record_ahead: int = 4

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fallbacks = 0
        self.frames = 0
        self.sent_bytes = 0
        self.recordings = 0
        self._frame_lock = threading.RLock()
        self._backgrounds: OrderedDict[str, bytes] = OrderedDict()
        self._recorded: OrderedDict = OrderedDict()  # (id(live), key) -> (live, Frame, background key)
        self._sent: set[str] = set()
        self._page_frames: OrderedDict[int, None] = OrderedDict()  # ids of the frames the page keeps (of the last sent)
        self._last: tuple | None = None  # (tick, frames, assets, their contents) of the last message sent
        self.last: Frame | None = None
        self.last_background = ""
        self.on_msg(self._on_page)

    # -- the kernel's side of the exchange ---------------------------------------------------------

    def show(self, live, draw, key=None, tick: int = 0, ahead=(), stop=None) -> bool:
        """Record ``live``'s frame of ``draw`` and send its ops (or, if it cannot be recorded, its PNG); True for ops.

        Parameters
        ----------
        live : LiveFigure
        draw : callable
            Adds the frame's artists (see :meth:`LiveFigure.record`).
        key : hashable, optional
            Names the state ``draw`` draws, so that its recorded frame is kept and reused (None: record it every time).
        tick : int
            The Play's value this frame is for (0 when nothing plays).
        ahead : sequence of (key, draw)
            The frames of ticks ``tick + 1, tick + 2, ...`` as the model will make them: the page shows
            each when the Play reaches its tick, if the kernel's own frame for it has not come first.
            Those not recorded before are recorded up to :attr:`record_ahead` of them; the message
            ends there (the next one goes on from where it ended).
        stop : callable, optional
            Asked before each frame ahead is recorded: True ends the message there (a student's move
            came, and its frame should not wait for these).
        """
        try:
            with self._frame_lock:
                shown = [self._frame_of(live, draw, key)]
                budget = self.record_ahead
                for k, d in ahead:
                    # frames recorded before cost nothing; new ones at most record_ahead a message, so that
                    # the first message of a Play goes at once and the next ones lengthen what the page has
                    if not self._has(live, k):
                        if budget <= 0 or (stop is not None and stop()):
                            break
                        budget -= 1
                    shown.append(self._frame_of(live, d, k))
        except RecordingError:
            with self._frame_lock:
                self.fallbacks += 1
                png = live.frame(draw)
                name = f"png{self.frames}"
                self._backgrounds[name] = png
                self._trim()
                header = {"size": list(live.canvas.get_width_height()), "background": name,
                          "styles": [], "clips": [], "pictures": []}
                self._send_frames(int(tick), [(None, name, header)], [name])
            self.last = None
            return False
        with self._frame_lock:
            self.last, self.last_background = shown[0]
            for _, background in shown:
                self._backgrounds.move_to_end(background)
            self._send_frames(int(tick), [(f, bg, None) for f, bg in shown],
                              [k for f, bg in shown for k in (bg, *f.pictures)])
        return True

    def _has(self, live, key) -> bool:
        kept = None if key is None else self._recorded.get((id(live), key))
        return kept is not None and kept[0] is live and kept[2] in self._backgrounds

    def _frame_of(self, live, draw, key) -> tuple[Frame, str]:
        """The recorded frame of ``draw`` over ``live``'s background and that background's key (kept by ``key``)."""
        if self._has(live, key):
            kept = self._recorded[(id(live), key)]
            self._recorded.move_to_end((id(live), key))
            return kept[1], kept[2]
        frame = record(live, draw)
        self.recordings += 1
        background = live.background_key
        if background not in self._backgrounds:
            self._backgrounds[background] = image_png(live.background_rgba())  # now: the next record may change it
        self._trim()
        if key is not None:
            self._recorded[(id(live), key)] = (live, frame, background)  # holds live: its id is not reused
            while len(self._recorded) > self.recorded_kept:
                self._recorded.popitem(last=False)
        return frame, background

    def _trim(self) -> None:
        while len(self._backgrounds) > self.keep:
            self._backgrounds.popitem(last=False)

    def asset(self, key: str) -> bytes | None:
        """The PNG of a background or picture the page was sent (None if no longer kept)."""
        png = self._backgrounds.get(key)
        return png if png is not None else _pictures.png.get(key)

    def _send_frames(self, tick: int, frames: list, assets: list[str]) -> None:
        """Send the assets the page has not had (in order, before the frames) and one message of the frames
        of ticks ``tick, tick + 1, ...``, unless it is the last message again.

        ``frames`` holds ``(frame, background, header)``: a recorded :class:`Frame` over ``background``
        (``header`` None), or a PNG fallback's header (``frame`` None). A frame the page was sent
        lately goes as ``{"ref": id}``, without its buffers.
        """
        same = [(bg, f.width, f.height, f.styles, f.clips, f.pictures, f.buffers()) if f is not None else h
                for f, bg, h in frames]
        if self._last is not None and self._last[3] == same and self._last[0] == tick:
            return  # a redraw of the same state: the page shows it already
        heads, buffers = [], []
        for frame, background, header in frames:
            if frame is None:
                heads.append(header)
                buffers += [b"", b"", b""]
            elif frame.id in self._page_frames:
                self._page_frames.move_to_end(frame.id)
                heads.append({"ref": frame.id})
            else:
                heads.append(frame.header(background))
                buffers += frame.buffers()
                self._page_frames[frame.id] = None
        while len(self._page_frames) > self.page_keeps:
            self._page_frames.popitem(last=False)
        message = {"kind": "frames", "tick": tick, "frames": heads}
        for key in dict.fromkeys(assets):
            if key not in self._sent:
                self._send_asset(key)
        self.send(message, buffers)
        self._last = (tick, frames, assets, same)
        self.frames += 1
        self.sent_bytes += sum(map(len, buffers)) + len(json.dumps(message))

    def _send_asset(self, key: str) -> None:
        png = self.asset(key)
        if png is None:
            return  # evicted: the page will ask, and the next frame brings a fresh one
        self.send({"kind": "asset", "key": key}, [png])
        if len(self._sent) > 4096:
            self._sent.clear()  # the page keeps far fewer; it asks for what it lacks
        self._sent.add(key)
        self.sent_bytes += len(png)

    def _on_page(self, _widget, content, _buffers) -> None:
        """A page's request: ``hello`` (a new view: send the last frame again) or ``need`` (assets it lacks)."""
        if not isinstance(content, dict):
            return
        with self._frame_lock:
            if content.get("kind") == "need":
                for key in content.get("keys", [])[:64]:
                    if isinstance(key, str):
                        self._send_asset(key)
            if content.get("kind") in ("hello", "need") and self._last is not None:
                # whole frames: a new view (a reloaded page, a second view) has none of the ones named lately
                self._page_frames.clear()
                tick, frames, assets, _ = self._last
                self._last = None
                self._send_frames(tick, frames, assets)
