"""One interactive app per chapter (ipywidgets). Thin: they call coursekit's layers and draw.

Use them as ``ck.viz.widgets.ch04.bind_pose_app()``; the per-chapter modules are re-exported here.
Every app is built on :mod:`coursekit.viz.widgets.base` (an :class:`~coursekit.viz.widgets.base.App`
with a coalesced redraw, a :class:`~coursekit.viz.widgets.base.Player` for Play, PNGs shown at their
natural size).
"""

from . import base, canvas, ch01, ch02, ch02b, ch03, ch04, ch05, ch06, ch07, ch08, ch09  # noqa: F401
from .base import App, Player

__all__ = ["App", "Player", "base", "ch01", "ch02", "ch02b", "ch03", "ch04", "ch05", "ch06", "ch07", "ch08", "ch09"]
