"""Interactive app of chapter 08: the dual number playground.

Type a function of x (``sin(x) * exp(x)``, ``x**3 - 2*x``, ``sqrt(1 + x*x)`` ...) and a point; the app
evaluates it once on the dual number :math:`x + \\varepsilon` and shows the value and the exact
derivative, next to forward and central finite differences for several step sizes h, and a plot of
their errors against h: too large an h is inaccurate (truncation), too small an h cancels digits
(rounding); the dual number has neither problem.
"""

from __future__ import annotations

import io
import math

import numpy as np

from ... import numbers as N

__all__ = ["DualPlayground", "dual_playground", "evaluate_expression", "ALLOWED_NAMES"]

#: The names an expression may use: coursekit.numbers' functions (they work on floats and duals) and constants.
ALLOWED_NAMES = {
    "sin": N.sin, "cos": N.cos, "tan": N.tan, "exp": N.exp, "log": N.log, "sqrt": N.sqrt, "pow": N.pow,
    "atan": N.atan, "asin": N.asin, "acos": N.acos, "atan2": N.atan2, "hypot": N.hypot, "abs": abs,
    "pi": math.pi, "e": math.e,
}


def evaluate_expression(expression: str):
    """Turn the text of an expression in ``x`` into a function ``f(x)`` (floats or duals).

    Only :data:`ALLOWED_NAMES` and ``x`` are visible to the expression (no builtins).

    Raises
    ------
    NumberError
        If the text does not parse, or uses a name that is not allowed.
    """
    from ...errors import NumberError

    text = str(expression).strip().replace("^", "**")
    try:
        code = compile(text, "<expression>", "eval")
    except SyntaxError as exc:
        raise NumberError(f"cannot read {expression!r}: {exc.msg}; write e.g. sin(x) * exp(x)") from None
    unknown = [n for n in code.co_names if n not in ALLOWED_NAMES and n != "x"]
    if unknown:
        raise NumberError(f"unknown name {unknown[0]!r}; use x and {', '.join(sorted(ALLOWED_NAMES))}")

    def f(x):
        return eval(code, {"__builtins__": {}}, {**ALLOWED_NAMES, "x": x})  # noqa: S307 - names restricted above

    return f


def _table(f, x: float, steps) -> str:
    value, exact = N.derivative(f, x)
    fx = float(f(x))
    rows = ["<tr><th>step h</th><th>forward difference</th><th>its error</th><th>central difference</th><th>its error</th></tr>"]
    for h in steps:
        fwd = (float(f(x + h)) - fx) / h
        cen = (float(f(x + h)) - float(f(x - h))) / (2 * h)
        rows.append(
            f"<tr><td>{h:.0e}</td><td>{fwd:.12g}</td><td>{abs(fwd - exact):.1e}</td>"
            f"<td>{cen:.12g}</td><td>{abs(cen - exact):.1e}</td></tr>"
        )
    head = (f"<p>f({x:g}) = <b>{value:.16g}</b>; exact derivative by dual numbers f'({x:g}) = <b>{exact:.16g}</b> "
            "(one evaluation of f on x + ε)</p>")
    return head + "<table>" + "".join(rows) + "</table>"


class DualPlayground:
    """Text box for f(x), a value for x, and the value, exact derivative and finite differences.

    Attributes
    ----------
    widget : ipywidgets.VBox
    """

    STEPS = (1e-1, 1e-3, 1e-5, 1e-8, 1e-11, 1e-14)

    def __init__(self, expression: str = "sin(x) * exp(x)", x: float = 1.0):
        import ipywidgets as W

        self.expression = W.Text(value=expression, description="f(x) =", continuous_update=False, layout=W.Layout(width="420px"))
        self.x = W.FloatText(value=float(x), description="x =", layout=W.Layout(width="200px"))
        self.result = W.HTML()
        self.image = W.Image(format="png", layout=W.Layout(width="480px"))
        self.expression.observe(self._update, names="value")
        self.x.observe(self._update, names="value")
        self.widget = W.VBox([W.HBox([self.expression, self.x]), self.result, self.image])
        self._update()

    def _update(self, *_):
        try:
            f = evaluate_expression(self.expression.value)
            x = float(self.x.value)
            self.result.value = _table(f, x, self.STEPS)
            self.image.value = self._plot(f, x)
        except (ValueError, ArithmeticError, TypeError) as exc:  # NumberError is a ValueError
            self.result.value = f"<p style='color:#b00'>{type(exc).__name__}: {exc}</p>"
            self.image.value = b""

    @staticmethod
    def _plot(f, x) -> bytes:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.figure import Figure

        from ..dq import plot_dual_derivative

        fig = plot_dual_derivative(f, x, fig=Figure(figsize=(5.5, 3.6)))
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=80)
        return buf.getvalue()

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def dual_playground(expression: str = "sin(x) * exp(x)", x: float = 1.0) -> DualPlayground:
    """The chapter 08 app: ``ck.viz.widgets.ch08.dual_playground()`` in a notebook cell."""
    return DualPlayground(expression, x)


del np
