"""A reference replayer of :class:`coursekit.viz.widgets.canvas.Frame` ops, for the tests: what the page's canvas draws.

Paths and markers are filled and stroked by a fresh Agg renderer from the recorded canvas-pixel
vertices (only y flipped back); pictures are resampled here with numpy (nearest, or bilinear on
premultiplied alpha, at each output pixel's centre through the inverse of the recorded canvas
transform) and composited with Porter-Duff *over*. Nothing of coursekit's recording or
``AffineImage``'s Pillow path is reused.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.path import Path
from matplotlib.transforms import Bbox, IdentityTransform, TransformedPath
from PIL import Image

from coursekit.viz.widgets.canvas import OP_IMAGE, OP_MARKERS, OP_PATH

_MPL_CODES = np.array([0, Path.MOVETO, Path.LINETO, Path.CURVE3, Path.CURVE4, Path.CLOSEPOLY], np.uint8)
_CAPS = {"butt": "butt", "round": "round", "square": "projecting"}


def png_rgba(png: bytes) -> np.ndarray:
    """``(h, w, 4)`` uint8, row 0 at the top."""
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))


def _path(frame, start: int, count: int, height: int, dy: float = 0.0) -> Path:
    xy = frame.vertices[start:start + count].astype(float)
    xy[:, 1] = height - (xy[:, 1] + dy)
    return Path(xy, _MPL_CODES[frame.codes[start:start + count]])


def _gc(renderer, frame, style, clip: int, height: int):
    gc = renderer.new_gc()
    fill, stroke, width, dashes, cap, join, alpha = style
    if clip >= 0:
        box, cstart, ccount = frame.clips[clip]
        if box is not None:
            x, y, w, h = box
            gc.set_clip_rectangle(Bbox([[x, height - y - h], [x + w, height - y]]))
        if ccount:
            gc.set_clip_path(TransformedPath(_path(frame, cstart, ccount, height), IdentityTransform()))
    gc.set_linewidth(width * 72.0 / renderer.dpi if stroke else 0.0)
    gc.set_foreground(stroke if stroke else (0, 0, 0, 0), isRGBA=True)
    if dashes:
        gc.set_dashes(dashes[0] * 72.0 / renderer.dpi, [d * 72.0 / renderer.dpi for d in dashes[1]])
    gc.set_capstyle(_CAPS[cap])
    gc.set_joinstyle(join)
    return gc, fill


def _sample(picture: np.ndarray, m: np.ndarray, smooth: bool, width: int, height: int):
    """``picture`` drawn through the canvas transform ``m`` (2x3): premultiplied RGBA ``(height, width, 4)`` in 0..1."""
    M = np.vstack([m, [0.0, 0.0, 1.0]])
    inv = np.linalg.inv(M)
    h, w = picture.shape[:2]
    corners = M[:2, :2] @ np.array([[0, w, 0, w], [0, 0, h, h]], float) + M[:2, 2:]
    x0, y0 = np.clip(np.floor(corners.min(axis=1)).astype(int) - 1, 0, [width, height])
    x1, y1 = np.clip(np.ceil(corners.max(axis=1)).astype(int) + 1, 0, [width, height])
    out = np.zeros((height, width, 4))
    if x1 > x0 and y1 > y0:
        out[y0:y1, x0:x1] = _sample_box(picture, inv, smooth, x0, y0, x1, y1)
    return out


def _sample_box(picture, inv, smooth, x0, y0, x1, y1):
    ys, xs = np.mgrid[y0:y1, x0:x1] + 0.5
    u = inv[0, 0] * xs + inv[0, 1] * ys + inv[0, 2]
    v = inv[1, 0] * xs + inv[1, 1] * ys + inv[1, 2]
    pre = picture.astype(float) / 255.0
    pre[..., :3] *= pre[..., 3:]
    h, w = picture.shape[:2]
    if not smooth:
        c, r = np.floor(u).astype(int), np.floor(v).astype(int)
        inside = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        out = np.zeros((*u.shape, 4))
        out[inside] = pre[r[inside], c[inside]]
        return out
    # bilinear between texel centres; outside the picture it is transparent
    padded = np.zeros((h + 2, w + 2, 4))
    padded[1:-1, 1:-1] = pre
    fu, fv = u - 0.5 + 1, v - 0.5 + 1
    c0, r0 = np.floor(fu).astype(int), np.floor(fv).astype(int)
    tu, tv = (fu - c0)[..., None], (fv - r0)[..., None]
    inside = (fu >= 0) & (fu <= w + 1) & (fv >= 0) & (fv <= h + 1)
    c0, r0 = np.clip(c0, 0, w), np.clip(r0, 0, h)
    c1, r1 = c0 + 1, r0 + 1
    out = ((1 - tu) * (1 - tv) * padded[r0, c0] + tu * (1 - tv) * padded[r0, c1]
           + (1 - tu) * tv * padded[r1, c0] + tu * tv * padded[r1, c1])
    out[~inside] = 0
    # the inner edge: a pixel centre outside the picture's own rectangle gets nothing, as on a canvas
    outside = (u < 0) | (u > w) | (v < 0) | (v > h)
    out[outside] = 0
    return out


def _clip_mask(frame, clip: int, width: int, height: int, dpi: float) -> np.ndarray:
    """Coverage ``(height, width)`` in 0..1 of an op's clip (the rectangle and the clip path)."""
    mask = np.ones((height, width))
    if clip < 0:
        return mask
    box, cstart, ccount = frame.clips[clip]
    if box is not None:
        x, y, w, h = box
        rect = np.zeros((height, width))
        rect[max(0, y):max(0, y + h), max(0, x):max(0, x + w)] = 1
        mask *= rect
    if ccount:
        r = RendererAgg(width, height, dpi)
        gc = r.new_gc()
        gc.set_linewidth(0)
        r.draw_path(gc, _path(frame, cstart, ccount, height), IdentityTransform(), (1, 1, 1, 1))
        mask *= np.asarray(r.buffer_rgba())[..., 3] / 255.0
    return mask


def replay(frame, background: np.ndarray, pictures: dict[str, np.ndarray], dpi: float) -> np.ndarray:
    """The frame drawn over ``background`` (``(h, w, 4)`` uint8, row 0 at the top): ``(h, w, 4)`` uint8."""
    height, width = background.shape[:2]
    renderer = RendererAgg(width, height, dpi)
    gc = renderer.new_gc()
    renderer.draw_image(gc, 0, 0, np.ascontiguousarray(background[::-1]))
    for kind, s, c, start, count, ostart, ocount, picture in frame.table:
        style = frame.styles[s]
        if kind == OP_PATH:
            gc, fill = _gc(renderer, frame, style, c, height)
            renderer.draw_path(gc, _path(frame, start, count, height), IdentityTransform(), fill)
        elif kind == OP_MARKERS:
            for ox, oy in frame.vertices[ostart:ostart + ocount].astype(float):
                gc, fill = _gc(renderer, frame, style, c, height)
                path = _path(frame, start, count, height, dy=oy)
                path = Path(path.vertices + (ox, 0.0), path.codes)
                renderer.draw_path(gc, path, IdentityTransform(), fill)
        elif kind == OP_IMAGE:
            m = frame.vertices[start:start + 3].astype(float).T  # columns (a, b), (c, d), (e, f)
            layer = _sample(pictures[frame.pictures[picture]], m, bool(ostart), width, height)
            layer *= (style[6] * _clip_mask(frame, c, width, height, dpi))[..., None]
            under = np.asarray(renderer.buffer_rgba()).astype(float) / 255.0
            under[..., :3] *= under[..., 3:]
            over = layer + under * (1 - layer[..., 3:])
            a = over[..., 3:]
            straight = np.where(a > 0, over / np.maximum(a, 1e-12), 0)
            straight[..., 3:] = a
            out = np.round(straight * 255).astype(np.uint8)
            renderer = RendererAgg(width, height, dpi)
            gc = renderer.new_gc()
            renderer.draw_image(gc, 0, 0, np.ascontiguousarray(out[::-1]))
    return np.asarray(renderer.buffer_rgba()).copy()
