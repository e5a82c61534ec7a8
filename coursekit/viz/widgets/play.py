r"""Play, pause and stop with the clock in the page: :class:`PagePlay`, the Play of a page-drawn app.

``ipywidgets.Play`` runs its clock in the page but sets its next tick ``interval`` after the last one
ran, and sends every tick to the kernel. On a busy 2-core machine the first makes Play slower than
real time (17 ticks a second for a 50 ms interval, measured in ``benchmarks/widgets.py``), and the
second costs the page, for every tick, a message and the kernel's busy and idle status updates, which
JupyterLab's toolbar lays out again. Where the page draws the frames (frames sent ahead of the Play,
:mod:`coursekit.viz.widgets.canvas`, :mod:`coursekit.viz.widgets.meshview`), neither is needed:

- the value follows wall time, :math:`v = v_0 + \lfloor (t - t_0) / \mathrm{interval} \rfloor`, so a
  late tick is skipped, not delayed, and an animation plays in real time;
- each tick is set on the page's model (the views there follow it) and sent to the kernel at most
  every ``report`` milliseconds: the kernel advances the model by the ticks since the last report, as
  :class:`~coursekit.viz.widgets.base.Player` does for a jump of several ticks, and sends the frames
  of the ticks after it.

The traits are the ones of ``ipywidgets.Play`` that :class:`~coursekit.viz.widgets.base.Player` uses.
"""

from __future__ import annotations

from pathlib import Path

import anywidget
import traitlets

__all__ = ["PagePlay"]


class PagePlay(anywidget.AnyWidget):
    """Play, pause and stop buttons; while playing, ``value`` counts ticks of ``interval`` ms of wall time.

    Attributes
    ----------
    value : int
        Ticks played (the page's clock); stop sets it back to ``min``.
    playing : bool
        Set by the page's buttons; the kernel stops it by setting False (the end of a range).
    interval : int
        Milliseconds a tick.
    report : int
        Milliseconds between the page's messages of ``value`` to the kernel while playing.
    min, max : int
        The range of ``value`` (the clock stops at ``max``).
    description : str
    disabled : bool
    """

    _esm = Path(__file__).with_name("play.js")
    # the page set it: no echo back (ipywidgets echoes a page's updates for other views of the widget)
    value = traitlets.Int(0).tag(sync=True, echo_update=False)
    playing = traitlets.Bool(False).tag(sync=True)
    interval = traitlets.Int(100).tag(sync=True)
    report = traitlets.Int(100).tag(sync=True)
    min = traitlets.Int(0).tag(sync=True)
    max = traitlets.Int(10**9).tag(sync=True)
    description = traitlets.Unicode("").tag(sync=True)
    disabled = traitlets.Bool(False).tag(sync=True)
