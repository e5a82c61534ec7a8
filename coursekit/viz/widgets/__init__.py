"""One interactive app per chapter (ipywidgets). Thin: they call coursekit's layers and draw.

Use them as ``ck.viz.widgets.ch04.bind_pose_app()``; the per-chapter modules are re-exported here.
"""

from . import ch01, ch02, ch03, ch04, ch05, ch06, ch07, ch08, ch09  # noqa: F401
