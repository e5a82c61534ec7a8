r"""An image drawn through an affine map, resampled by Pillow: a sprite on its plane in a few hundred microseconds.

A cut-out character is a few dozen images, each on its own plane: ``imshow`` with an affine
transform (:func:`coursekit.viz.sprites.plot_rig`, :func:`~coursekit.viz.sprites.plot_gbot`).
Matplotlib makes each through masked arrays, a colormap pass and Agg's general resampler, 2-3 ms an
image at a widget's resolution; a character of 33 pieces costs 80 ms a frame. :class:`AffineImage`
is the same :class:`matplotlib.image.AxesImage` (in ``ax.images``, clipped, z-ordered and drawn by
every backend as usual) whose pixels come from one :meth:`PIL.Image.Image.transform`.

Each output pixel centre :math:`(X + \tfrac12, Y + \tfrac12)` of the drawn rectangle (display pixels, y up) is mapped back
to the image's pixel grid by the inverse of

.. math::

    M = T\,P, \qquad P = \begin{pmatrix} (r - l)/w & 0 & l \\ 0 & (b - t)/h & t \\ 0 & 0 & 1 \end{pmatrix},

where :math:`P` puts pixel :math:`(c, \rho)` (column, row from the top, continuous, :math:`w \times h`
pixels) on the extent :math:`(l, r, b, t)` the way ``imshow(origin="upper")`` does, and :math:`T` is
the artist's transform to display pixels (the plane's affine map, then the axes' data transform), and
sampled there (nearest or bilinear, on premultiplied alpha). Outside the image it is transparent.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from matplotlib.image import AxesImage
from matplotlib.transforms import IdentityTransform

__all__ = ["AffineImage", "draw_affine_image"]

_RESAMPLE = {"nearest": "NEAREST", "none": "NEAREST", "bilinear": "BILINEAR"}
_PIL: dict = {}  # (id(array), mode) -> (array, Pillow image), oldest first
_PIL_SIZE = 256
_PIL_LOCK = threading.Lock()


class AffineImage(AxesImage):
    """An ``AxesImage`` of an RGB(A) picture whose pixels Pillow resamples through the artist's affine transform.

    Anything it does not cover (a colormapped 2D array, an interpolation other than ``"nearest"``,
    ``"none"`` and ``"bilinear"``, a non-affine transform such as a log axis) is made by
    :class:`~matplotlib.image.AxesImage` as usual. Unlike ``imshow`` it does not touch the axes'
    data limits: the caller sets them.
    """

    def set_data(self, A):
        a = np.asarray(A)
        if a.dtype == np.uint8 and a.ndim == 3 and a.shape[2] in (3, 4):
            # a picture as it is (AxesImage copies it into a masked array first, a millisecond each)
            self._A, self._imcache, self.stale = a, None, True
        else:
            super().set_data(A)

    #: A box in data coordinates that holds everything visible of the image (e.g. the polygon it is
    #: clipped to), or None: only pixels inside it are resampled.
    region = None

    def _pil_image(self, mode: str):
        """The picture as a Pillow image, made once for each array (a part's cell is drawn frame after frame).

        ``"RGBa"`` (premultiplied alpha) for bilinear sampling, so that transparent texels do not bleed
        their colour into the edges; ``"RGBA"`` for nearest.
        """
        from PIL import Image

        key = (id(self._A), mode)
        hit = _PIL.get(key)
        if hit is None or hit[0] is not self._A:
            im = Image.fromarray(np.ascontiguousarray(self.to_rgba(self._A, bytes=True)), "RGBA")
            hit = (self._A, im if mode == "RGBA" else im.convert(mode))
            with _PIL_LOCK:  # apps draw on their own threads
                while len(_PIL) >= _PIL_SIZE:
                    _PIL.pop(next(iter(_PIL)))
                _PIL[key] = hit  # holds the array, so its id is not reused while it is here
        return hit[1]

    def _grid_to_display(self) -> np.ndarray:
        """:math:`M = T P`: the picture's pixel grid (column, row from the top) to display pixels, ``(3, 3)``."""
        h, w = self.get_array().shape[:2]
        l, r, b, t = self.get_extent()
        P = np.array([[(r - l) / w, 0.0, l], [0.0, (b - t) / h, t], [0.0, 0.0, 1.0]])
        return self.get_transform().get_affine().get_matrix() @ P

    def draw(self, renderer):
        # A renderer that draws pictures through an affine map itself (the page's canvas,
        # coursekit.viz.widgets.canvas.Recorder) gets the picture once and M, not pixels resampled each frame.
        picture = getattr(renderer, "draw_picture", None)
        A = self.get_array()
        mode = _RESAMPLE.get(str(self.get_interpolation()))
        if (picture is None or not self.get_visible() or mode is None or A is None or A.ndim != 3
                or not self.get_transform().is_affine):
            return super().draw(renderer)
        M = self._grid_to_display()
        if np.all(np.isfinite(M)):
            gc = renderer.new_gc()
            self._set_gc_clip(gc)
            gc.set_alpha(self._get_scalar_alpha())
            picture(gc, lambda: np.ascontiguousarray(self.to_rgba(A, bytes=True)), M, mode == "BILINEAR", source=A)
            gc.restore()
        self.stale = False

    def make_image(self, renderer, magnification=1.0, unsampled=False):
        trans = self.get_transform()
        A = self.get_array()
        mode = _RESAMPLE.get(str(self.get_interpolation()))
        if unsampled or mode is None or A is None or A.ndim != 3 or not trans.is_affine:
            return super().make_image(renderer, magnification, unsampled)
        from PIL import Image

        h, w = A.shape[:2]
        M = self._grid_to_display()
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        if not np.all(np.isfinite(M)) or abs(det) < 1e-300:
            return None, 0, 0, None
        corners = M[:2, :2] @ np.array([[0, w, 0, w], [0, 0, h, h]], float) + M[:2, 2:]
        clip = (self.get_clip_box() or self.axes.bbox) if self.get_clip_on() else self.get_figure(root=True).bbox
        lo, hi = np.maximum(corners.min(axis=1), clip.min), np.minimum(corners.max(axis=1), clip.max)
        if self.region is not None:
            box = self.axes.transData.transform(np.asarray(self.region, float))
            lo, hi = np.maximum(lo, box.min(axis=0)), np.minimum(hi, box.max(axis=0))
        if np.any(hi <= lo):
            return None, 0, 0, None
        x0, y0, x1, y1 = math.floor(lo[0]), math.floor(lo[1]), math.ceil(hi[0]), math.ceil(hi[1])
        m = float(magnification)
        W, H = max(1, math.ceil((x1 - x0) * m)), max(1, math.ceil((y1 - y0) * m))
        # output pixel (X, Y) is display point (x0 + X / m, y0 + Y / m): row 0 at the bottom, as draw_image takes it
        B = np.array([[1.0 / m, 0.0, x0], [0.0, 1.0 / m, y0], [0.0, 0.0, 1.0]])
        inv = np.linalg.inv(M) @ B
        pil = "RGBA" if mode == "NEAREST" else "RGBa"
        out = self._pil_image(pil).transform((W, H), Image.Transform.AFFINE, tuple(inv[:2].ravel()),
                                             resample=getattr(Image.Resampling, mode))
        if pil != "RGBA":
            out = out.convert("RGBA")
        return np.array(out), x0, y0, IdentityTransform()  # a copy: draw_image wants a writeable array


def draw_affine_image(ax, image, extent=(0.0, 1.0, 0.0, 1.0), transform=None, interpolation: str = "nearest",
                      **kwargs) -> AffineImage:
    """Draw an RGB(A) ``image`` on ``extent`` through ``transform`` (default ``ax.transData``) as an :class:`AffineImage`.

    The same as ``ax.imshow(image, extent=extent, interpolation=interpolation, **kwargs)`` followed by
    ``set_transform(transform)``, except that the axes' limits and aspect are left alone.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    image : (h, w, 3) or (h, w, 4) array
        Row 0 at the top (``origin="upper"``); uint8, or float in [0, 1].
    extent : (l, r, b, t) float
        Where the image's left, right, bottom and top edges go, in the coordinates ``transform`` maps.
    transform : matplotlib.transforms.Transform, optional
    interpolation : {"nearest", "bilinear"}
    **kwargs
        Artist properties (``zorder``, ``alpha``, ``clip_path``...).

    Returns
    -------
    AffineImage
    """
    im = AffineImage(ax, interpolation=interpolation, extent=extent, origin="upper")
    im.set_data(image)
    im.set_clip_box(ax.bbox)  # the axes' rectangle (imshow's clip path, ax.patch, costs a millisecond to set)
    if transform is not None:
        im.set_transform(transform)
    im.set(**kwargs)
    ax.add_image(im)
    return im
