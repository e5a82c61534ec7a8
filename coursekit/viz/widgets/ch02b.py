r"""Interactive app of chapter 02b: three Euler angle sliders turn a gimbal, and show where it locks.

Euler order ``"xyz"``, :math:`R = R_z(\gamma)\,R_y(\beta)\,R_x(\alpha)`: the outer ring turns about the
fixed :math:`z`, the middle about its own :math:`y`, the inner about its own :math:`x`
(:mod:`coursekit.viz.rotations`). The figure shows the rings and the object they carry, and, measured
for every :math:`\beta`, the volume the three ring axes span (:math:`|\cos\beta|`). The readout
measures the lost degree of freedom directly: it turns :math:`\alpha` and :math:`\gamma` by the same
small amount, once in the same sense and once in opposite senses, and reports how far the object
turned each time. Away from the lock both move it; at :math:`\beta = 90°` the first moves it not at
all (only :math:`\gamma - \alpha` matters), at :math:`\beta = -90°` the second (only :math:`\gamma + \alpha`).
"""

from __future__ import annotations

import numpy as np

from ...transforms import quat_angle, quat_from_euler
from ..rotations import _draw_gimbal_state, _gimbal_canvas, gimbal_axes, plot_gimbal
from .base import App
from .live import LiveFigure

__all__ = ["GimbalApp", "gimbal_app", "gimbal_figure", "lock_probe"]

#: Degrees by which the readout nudges alpha and gamma to probe the lost degree of freedom.
PROBE_DEGREES = 10.0


def gimbal_figure(degrees):
    """The figure the app shows for Euler angles ``degrees = (alpha, beta, gamma)`` in degrees.

    Returns
    -------
    coursekit.viz.figure.Figure
    """
    return plot_gimbal(np.radians(np.asarray(degrees, dtype=np.float64)))


def lock_probe(degrees, nudge: float = PROBE_DEGREES) -> tuple[float, float]:
    """How far the object turns (degrees) when alpha and gamma are both nudged by ``nudge`` degrees.

    Returns
    -------
    same, opposite : float
        The rotation angle between the current orientation and the one with ``(alpha + nudge, gamma + nudge)``,
        and with ``(alpha + nudge, gamma - nudge)``. One of them is 0 exactly when the gimbal is locked.
    """
    a, b, g = (float(x) for x in np.asarray(degrees, dtype=np.float64))
    now = quat_from_euler(np.radians([a, b, g]), "xyz")
    same = quat_from_euler(np.radians([a + nudge, b, g + nudge]), "xyz")
    opposite = quat_from_euler(np.radians([a + nudge, b, g - nudge]), "xyz")
    return float(np.degrees(quat_angle(now, same))), float(np.degrees(quat_angle(now, opposite)))


class GimbalApp(App):
    """Sliders for the Euler angles alpha (x), beta (y), gamma (z), in degrees, over a gimbal figure.

    Attributes
    ----------
    sliders : dict of str to ipywidgets.IntSlider
        ``"alpha"``, ``"beta"``, ``"gamma"``.
    readout : ipywidgets.HTML
        The measured lock probe (:func:`lock_probe`) and the determinant of the ring axes.
    image : ipywidgets.Image
    png : bytes
        The PNG last drawn.
    live : coursekit.viz.widgets.live.LiveFigure
        The figure, kept for the app's life: each state is drawn over its cached background.
    widget : ipywidgets.VBox
    """

    def __init__(self, degrees=(20, 30, 40), dpi: int = 72, background: bool | None = None):
        import ipywidgets as W

        super().__init__(background)
        self.dpi = dpi
        style = {"description_width": "150px"}
        names = {"alpha": "alpha, inner (x)", "beta": "beta, middle (y)", "gamma": "gamma, outer (z)"}
        self.sliders = {
            k: W.IntSlider(value=int(v), min=-180, max=180, step=5, description=f"{label} deg", style=style,
                           layout=W.Layout(width="420px"))
            for (k, label), v in zip(names.items(), degrees)
        }
        self.readout = W.HTML()
        self.image = self.figure_widget()
        self.png = b""
        self.live = LiveFigure(_gimbal_canvas(), dpi=self.dpi * self.scale)
        for s in self.sliders.values():
            self.on(s)
        self.widget = W.VBox([*self.sliders.values(), self.readout, self.image])
        self.start()

    def degrees(self) -> tuple[float, float, float]:
        """The slider values ``(alpha, beta, gamma)`` in degrees."""
        return tuple(float(self.sliders[k].value) for k in ("alpha", "beta", "gamma"))  # type: ignore[return-value]

    def draw(self) -> None:
        with self.lock:
            deg = self.degrees()
        axes, angles = self.live.fig.axes, np.radians(deg)
        self.show_live(self.image, self.live, lambda: _draw_gimbal_state(axes, angles))
        self.png = self.image.value
        same, opposite = lock_probe(deg)
        det = abs(float(np.linalg.det(gimbal_axes(np.radians(deg)))))
        locked = min(same, opposite) < 1e-3  # quat_angle reads about 1e-6 degrees for equal rotations (arccos near 1)
        self.readout.value = (
            f"|det| of the ring axes = <b>{det:.3f}</b> (= |cos beta|). Nudging alpha and gamma by "
            f"{PROBE_DEGREES:g} degrees each turns the object by <b>{same:.2f}</b> degrees (same sense) and "
            f"<b>{opposite:.2f}</b> degrees (opposite senses)"
            + ("; <b>gimbal lock</b>: one of the two nudges does nothing, so one degree of freedom is gone"
               if locked else "")
        )


def gimbal_app(degrees=(20, 30, 40), background: bool | None = None) -> GimbalApp:
    """Chapter 02b's app: Euler angle sliders over a gimbal that locks at beta = +-90 degrees.

    Parameters
    ----------
    degrees : (3,) int
        Initial ``(alpha, beta, gamma)`` in degrees (multiples of 5 fit the sliders).
    background : bool, optional
        Draw on a worker thread (default: inside a live kernel); see :class:`~coursekit.viz.widgets.base.App`.

    Returns
    -------
    GimbalApp
        Display it as the last expression of a cell.
    """
    return GimbalApp(degrees, background=background)
