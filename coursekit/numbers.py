r"""Scalar teaching number types: complex numbers, dual numbers, quaternions and dual quaternions.

These classes read like the slides of "Advanced Mesh Skinning"; they hold one number each and are
meant for learning and for checking, not for speed (the batched fast path is
:mod:`coursekit.transforms`).

- :class:`Complex` :math:`a + b\,i` with :math:`i^2 = -1`.
- :class:`Dual` :math:`a + b\,\varepsilon` with :math:`\varepsilon^2 = 0` and :math:`\varepsilon \ne 0`.
  A *nilpotent* element is a nonzero element some power of which is zero; :math:`\varepsilon` is
  not a real number at all (no nonzero real squares to 0), and certainly not "a positive integer".
- :class:`Quaternion` :math:`w + x\,i + y\,j + z\,k`, Hamilton product, scalar first.
- :class:`DualQuaternion` :math:`\hat Q = q + \varepsilon r`, a dual number whose parts are
  quaternions; a unit one encodes a rigid transform with :math:`r = \tfrac12 t\,q`.

Dual numbers give exact derivatives ("forward-mode automatic differentiation"): for a function built
from operations that know dual numbers,

.. math:: f(x + \varepsilon) = f(x) + f'(x)\,\varepsilon,

which :func:`derivative` and :func:`jacobian` use. The module functions :func:`sin`, :func:`cos`,
:func:`tan`, :func:`exp`, :func:`log`, :func:`sqrt`, :func:`pow`, :func:`atan2` ... accept floats,
:class:`Dual` and (where it makes sense) :class:`Complex`; ``numpy.sin(Dual(...))`` works too.

Equality
--------
``==`` is *exact*, component by component, as for Python's ``complex`` (so ``Dual(2, 0) == 2``).
For "equal within a tolerance" call ``a.isclose(b, rel_tol=1e-9, abs_tol=1e-12)``. Two dual
quaternions ``Q`` and ``-Q`` encode the same rigid transform but are not equal; use
:meth:`DualQuaternion.same_transform` for that.
"""

from __future__ import annotations

import cmath
import math
import operator
from typing import Callable, Iterable, Sequence

import numpy as np

from .errors import DualQuaternionError, NumberError, QuaternionError

__all__ = [
    "Complex",
    "Dual",
    "Quaternion",
    "DualQuaternion",
    "sin",
    "cos",
    "tan",
    "exp",
    "log",
    "sqrt",
    "pow",
    "atan",
    "atan2",
    "asin",
    "acos",
    "hypot",
    "derivative",
    "jacobian",
]

_REAL = (int, float, np.integer, np.floating)


def _fmt(x: float) -> str:
    """A short, readable number: ``2`` rather than ``2.0``."""
    s = f"{float(x):.6g}"
    return "0" if s == "-0" else s


def _signed(x: float) -> tuple[str, str]:
    """Sign and magnitude of a coefficient after the first, for ``a + b i`` style reprs."""
    x = float(x)
    return ("-", _fmt(-x)) if x < 0 else ("+", _fmt(x))


def _is_real(x) -> bool:
    return isinstance(x, _REAL) and not isinstance(x, bool)


def _close(a: float, b: float, rel_tol: float, abs_tol: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=rel_tol, abs_tol=abs_tol)


# ==================================================================================================
# Dual numbers
# ==================================================================================================


class Dual:
    r"""A dual number :math:`A = a + b\,\varepsilon` with :math:`\varepsilon^2 = 0`.

    The operators follow from that one rule, like the complex ones follow from :math:`i^2=-1`:

    .. math::

        (a + b\varepsilon)(c + d\varepsilon) &= ac + (ad + bc)\varepsilon \\
        \frac{a + b\varepsilon}{c + d\varepsilon} &= \frac{a}{c} + \frac{bc - ad}{c^2}\,\varepsilon
        \quad (c \ne 0)

    The dual part carries the derivative: ``f(Dual(x, 1)).dual == f'(x)``.

    Parameters
    ----------
    real : float
        The real part ``a``.
    dual : float or (n,) float, optional
        The dual part ``b`` (default 0). A vector dual part stands for one :math:`\varepsilon_i` per
        input with :math:`\varepsilon_i \varepsilon_j = 0`, so one evaluation gives a whole gradient;
        :func:`jacobian` uses that.

    Notes
    -----
    - ``==`` is exact; :meth:`isclose` is the tolerant comparison.
    - ``<``, ``<=``, ``>``, ``>=`` compare the real parts only (so that code with ``if x > 0`` still runs
      on dual numbers and differentiates the branch taken).
    - :meth:`magnitude` is the slides' magnitude, :math:`|a|` (a real number); ``abs(A)`` is the dual
      number :math:`|a| + \operatorname{sign}(a)\,b\,\varepsilon`, the function :math:`|x|` extended to duals.
    - ``float(A)`` raises :class:`NumberError`: silently dropping the dual part would lose the
      derivative. Use ``A.real``, or :func:`coursekit.numbers.sin` instead of :func:`math.sin`.
    """

    __slots__ = ("real", "dual")

    def __init__(self, real=0.0, dual=0.0):
        if isinstance(real, Dual) or isinstance(dual, Dual):
            raise NumberError(
                "Dual(real, dual): both parts must be real numbers, got a Dual inside a Dual "
                "(for nested duals use a hyper-dual type; here pass floats)"
            )
        if not _is_real(real):
            raise NumberError(f"Dual: real part must be a real number, got {real!r}")
        self.real = float(real)
        if np.ndim(dual) == 0:
            if not _is_real(dual) and not isinstance(dual, np.ndarray):
                raise NumberError(f"Dual: dual part must be a real number or a vector, got {dual!r}")
            self.dual = float(dual)
        else:
            d = np.asarray(dual, dtype=np.float64)
            if d.ndim != 1:
                raise NumberError(f"Dual: a vector dual part must be 1-D, got shape {d.shape}")
            self.dual = d

    # --- conversion --------------------------------------------------------------------------------
    @staticmethod
    def _lift(x) -> "Dual":
        if isinstance(x, Dual):
            return x
        if _is_real(x):
            return Dual(float(x), 0.0)
        raise TypeError

    def __float__(self):
        raise NumberError(
            f"float({self!r}): a dual number is not a float; take .real for the value, .dual for the "
            "derivative, and use coursekit.numbers.sin/cos/exp/... instead of math.sin/cos/exp/..."
        )

    def __bool__(self):
        return self.real != 0.0 or bool(np.any(self.dual != 0.0))

    # --- repr --------------------------------------------------------------------------------------
    def __repr__(self) -> str:
        if np.ndim(self.dual) == 0:
            sign, mag = _signed(self.dual)
            return f"Dual({_fmt(self.real)} {sign} {mag}ε)"
        parts = ", ".join(_fmt(v) for v in self.dual)
        return f"Dual({_fmt(self.real)} + [{parts}]ε)"

    __str__ = __repr__

    # --- comparison --------------------------------------------------------------------------------
    def __eq__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        return self.real == o.real and bool(np.all(np.asarray(self.dual) == np.asarray(o.dual)))

    def __hash__(self):
        if np.ndim(self.dual) == 0:
            return hash(self.real) if self.dual == 0.0 else hash((self.real, self.dual))
        raise TypeError("a Dual with a vector dual part is not hashable")

    def isclose(self, other, rel_tol: float = 1e-9, abs_tol: float = 1e-12) -> bool:
        """Whether both parts agree within ``math.isclose`` tolerances."""
        o = Dual._lift(other)
        d1 = np.atleast_1d(np.asarray(self.dual, dtype=float))
        d2 = np.atleast_1d(np.asarray(o.dual, dtype=float))
        d1, d2 = np.broadcast_arrays(d1, d2)
        return _close(self.real, o.real, rel_tol, abs_tol) and all(
            _close(x, y, rel_tol, abs_tol) for x, y in zip(d1, d2)
        )

    def _cmp(self, other, op):
        if isinstance(other, Dual):
            return op(self.real, other.real)
        if _is_real(other):
            return op(self.real, float(other))
        return NotImplemented

    def __lt__(self, other):
        return self._cmp(other, operator.lt)

    def __le__(self, other):
        return self._cmp(other, operator.le)

    def __gt__(self, other):
        return self._cmp(other, operator.gt)

    def __ge__(self, other):
        return self._cmp(other, operator.ge)

    # --- arithmetic --------------------------------------------------------------------------------
    def __neg__(self):
        return Dual(-self.real, -self.dual)

    def __pos__(self):
        return self

    def __add__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        return Dual(self.real + o.real, self.dual + o.dual)

    __radd__ = __add__

    def __sub__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        return Dual(self.real - o.real, self.dual - o.dual)

    def __rsub__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        return o - self

    def __mul__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        # (a + b e)(c + d e) = ac + (ad + bc) e + bd e^2, and e^2 = 0
        return Dual(self.real * o.real, self.real * o.dual + self.dual * o.real)

    __rmul__ = __mul__

    def inverse(self) -> "Dual":
        r""":math:`(a + b\varepsilon)^{-1} = \frac1a - \frac{b}{a^2}\varepsilon`; needs :math:`a \ne 0`.

        Raises
        ------
        NumberError
            If the real part is 0: then :math:`(b\varepsilon)(c + d\varepsilon) = bc\,\varepsilon`
            never equals 1, so no inverse exists (:math:`\varepsilon` is a zero divisor).
        """
        if self.real == 0.0:
            raise NumberError(
                f"cannot divide by {self!r}: its real part is 0, and a dual number b·ε has no inverse "
                "(ε·ε = 0, so nothing times b·ε gives 1); make the divisor's real part nonzero"
            )
        return Dual(1.0 / self.real, -self.dual / (self.real * self.real))

    def __truediv__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        if o.real == 0.0:
            o.inverse()  # raises the explanatory NumberError
        return Dual(self.real / o.real, (self.dual * o.real - self.real * o.dual) / (o.real * o.real))

    def __rtruediv__(self, other):
        try:
            o = Dual._lift(other)
        except TypeError:
            return NotImplemented
        return o / self

    def __pow__(self, other):
        return pow(self, other)

    def __rpow__(self, other):
        return pow(other, self)

    def __abs__(self):
        if self.real == 0.0 and np.any(self.dual != 0.0):
            raise NumberError(f"abs({self!r}): |x| has no derivative at x = 0")
        s = 1.0 if self.real > 0 else -1.0
        return Dual(abs(self.real), s * self.dual)

    # --- the slides' operators ---------------------------------------------------------------------
    def conjugate(self) -> "Dual":
        r"""Dual conjugate :math:`\bar A = a - b\varepsilon`; :math:`A\bar A = a^2`."""
        return Dual(self.real, -self.dual)

    def magnitude(self) -> float:
        r"""The magnitude of a dual number is that of its real part, :math:`|A| = |a|` (since :math:`A\bar A = a^2`)."""
        return abs(self.real)

    # --- numpy interoperation: numpy.sin(Dual) and object arrays of Duals --------------------------
    def sin(self):
        return sin(self)

    def cos(self):
        return cos(self)

    def tan(self):
        return tan(self)

    def exp(self):
        return exp(self)

    def log(self):
        return log(self)

    def sqrt(self):
        return sqrt(self)

    def arctan(self):
        return atan(self)

    def arcsin(self):
        return asin(self)

    def arccos(self):
        return acos(self)

    def arctan2(self, other):
        return atan2(self, other)

    def hypot(self, other):
        return hypot(self, other)

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        f = _UFUNCS.get(ufunc)
        if f is None or method != "__call__" or kwargs:
            return NotImplemented
        inputs = tuple(float(a) if isinstance(a, np.generic) and a.dtype.kind in "fiu" else a for a in inputs)
        if any(isinstance(a, np.ndarray) for a in inputs):
            return np.vectorize(f, otypes=[object])(*inputs)
        return f(*inputs)


# ==================================================================================================
# Functions extended to dual numbers (and to floats and complex numbers)
# ==================================================================================================


def _unary(x, name: str, real_f: Callable, deriv: Callable, complex_f: Callable | None = None):
    """Apply ``f`` to a float, Complex or Dual: :math:`f(a + b\\varepsilon) = f(a) + f'(a)\\,b\\,\\varepsilon`."""
    if isinstance(x, Dual):
        return Dual(real_f(x.real), deriv(x.real) * x.dual)
    if isinstance(x, Complex):
        if complex_f is None:
            raise NumberError(f"{name}: not defined for complex numbers here ({x!r})")
        return Complex._from_py(complex_f(complex(x)))
    if isinstance(x, complex):
        if complex_f is None:
            raise NumberError(f"{name}: not defined for complex numbers here ({x!r})")
        return complex_f(x)
    if isinstance(x, np.ndarray):
        return np.vectorize(lambda e: _unary(e, name, real_f, deriv, complex_f), otypes=[object if x.dtype == object else float])(x)
    if _is_real(x):
        return real_f(float(x))
    raise TypeError(f"{name}: expected a float, Dual or Complex, got {type(x).__name__}")


def _domain(name: str, ok: Callable[[float], bool], what: str, f: Callable[[float], float]):
    def g(a: float) -> float:
        if not ok(a):
            raise NumberError(f"{name}({_fmt(a)}): {what}")
        return f(a)

    return g


def sin(x):
    r"""Sine; :math:`\sin(a + b\varepsilon) = \sin a + b\cos a\,\varepsilon`."""
    return _unary(x, "sin", math.sin, math.cos, cmath.sin)


def cos(x):
    r"""Cosine; :math:`\cos(a + b\varepsilon) = \cos a - b\sin a\,\varepsilon`."""
    return _unary(x, "cos", math.cos, lambda a: -math.sin(a), cmath.cos)


def tan(x):
    r"""Tangent; :math:`\tan(a + b\varepsilon) = \tan a + \frac{b}{\cos^2 a}\varepsilon`."""
    return _unary(x, "tan", math.tan, lambda a: 1.0 / math.cos(a) ** 2, cmath.tan)


def exp(x):
    r"""Exponential; :math:`e^{a + b\varepsilon} = e^a + b e^a\varepsilon`."""
    return _unary(x, "exp", math.exp, math.exp, cmath.exp)


def log(x):
    r"""Natural logarithm; :math:`\log(a + b\varepsilon) = \log a + \frac{b}{a}\varepsilon`, :math:`a > 0`.

    Raises
    ------
    NumberError
        For a real (or Dual's real) part :math:`\le 0`.
    """
    f = _domain("log", lambda a: a > 0, "the logarithm needs a positive number", math.log)
    return _unary(x, "log", f, lambda a: 1.0 / a, cmath.log)


def sqrt(x):
    r"""Square root; :math:`\sqrt{a + b\varepsilon} = \sqrt a + \frac{b}{2\sqrt a}\varepsilon`.

    Raises
    ------
    NumberError
        For a negative real part (use a Complex), or for a Dual with real part 0 and a nonzero dual
        part (the derivative of :math:`\sqrt x` at 0 is infinite).
    """
    if isinstance(x, Dual):
        if x.real < 0:
            raise NumberError(f"sqrt({x!r}): negative real part; the square root is not real")
        if x.real == 0.0:
            if np.any(x.dual != 0.0):
                raise NumberError(f"sqrt({x!r}): the derivative of sqrt at 0 is infinite")
            return Dual(0.0, x.dual * 0.0)
    f = _domain("sqrt", lambda a: a >= 0, "negative number; use Complex for its square root", math.sqrt)
    return _unary(x, "sqrt", f, lambda a: 0.5 / math.sqrt(a), cmath.sqrt)


def atan(x):
    r"""Arctangent; :math:`\arctan(a + b\varepsilon) = \arctan a + \frac{b}{1 + a^2}\varepsilon`."""
    return _unary(x, "atan", math.atan, lambda a: 1.0 / (1.0 + a * a), cmath.atan)


def asin(x):
    r"""Arcsine; derivative :math:`1/\sqrt{1 - a^2}`, for :math:`|a| < 1` with duals."""
    f = _domain("asin", lambda a: -1.0 <= a <= 1.0, "outside [-1, 1]", math.asin)
    d = _domain("asin'", lambda a: -1.0 < a < 1.0, "the derivative is infinite at ±1", lambda a: 1.0 / math.sqrt(1 - a * a))
    return _unary(x, "asin", f, d, cmath.asin)


def acos(x):
    r"""Arccosine; derivative :math:`-1/\sqrt{1 - a^2}`, for :math:`|a| < 1` with duals."""
    f = _domain("acos", lambda a: -1.0 <= a <= 1.0, "outside [-1, 1]", math.acos)
    d = _domain("acos'", lambda a: -1.0 < a < 1.0, "the derivative is infinite at ±1", lambda a: -1.0 / math.sqrt(1 - a * a))
    return _unary(x, "acos", f, d, cmath.acos)


def atan2(y, x):
    r"""Angle of the point :math:`(x, y)`, :math:`\operatorname{atan2}(y, x) \in (-\pi, \pi]`.

    With duals: :math:`d\,\operatorname{atan2}(y, x) = \frac{x\,dy - y\,dx}{x^2 + y^2}`.

    Raises
    ------
    NumberError
        For duals at :math:`(0, 0)`, where the angle has no derivative.
    """
    if isinstance(y, Dual) or isinstance(x, Dual):
        y, x = Dual._lift(y), Dual._lift(x)
        r2 = x.real * x.real + y.real * y.real
        if r2 == 0.0:
            raise NumberError("atan2(0, 0) with dual numbers: the angle of the origin has no derivative")
        return Dual(math.atan2(y.real, x.real), (x.real * y.dual - y.real * x.dual) / r2)
    return math.atan2(float(y), float(x))


def hypot(x, y):
    r"""Length :math:`\sqrt{x^2 + y^2}` of a 2D vector, for floats or duals."""
    if isinstance(x, Dual) or isinstance(y, Dual):
        return sqrt(Dual._lift(x) * x + Dual._lift(y) * y)
    return math.hypot(float(x), float(y))


def pow(x, p):
    r"""Power :math:`x^p` for floats, Duals and Complex numbers.

    .. math::

        (a + b\varepsilon)^p &= a^p + p\,a^{p-1} b\,\varepsilon \quad (p \text{ real}) \\
        c^{a + b\varepsilon} &= c^a + c^a \ln c\; b\,\varepsilon \\
        X^Y &= e^{Y \log X} \quad (\text{both dual})

    Raises
    ------
    NumberError
        Where the result or its derivative is not a real number (a negative base with a non-integer
        exponent; a zero base with a negative exponent).
    """
    if isinstance(x, Complex) or isinstance(p, Complex) or isinstance(x, complex) or isinstance(p, complex):
        if isinstance(x, Dual) or isinstance(p, Dual):
            raise NumberError("pow: cannot mix Dual and Complex")
        r = complex(x) ** complex(p)
        return Complex._from_py(r)
    if isinstance(p, Dual):
        if isinstance(x, Dual):
            return exp(p * log(x))
        c = float(x)
        if c <= 0:
            raise NumberError(f"pow({_fmt(c)}, {p!r}): a dual exponent needs a positive base")
        v = c ** p.real
        return Dual(v, v * math.log(c) * p.dual)
    if isinstance(x, Dual):
        e = float(p)
        a = x.real
        if a < 0 and e != int(e):
            raise NumberError(f"pow({x!r}, {_fmt(e)}): negative base with a non-integer exponent is not real")
        if a == 0:
            if e < 0:
                raise NumberError(f"pow({x!r}, {_fmt(e)}): zero to a negative power")
            if e == 0:
                return Dual(1.0, x.dual * 0.0)
            if e < 1 and np.any(x.dual != 0.0):
                raise NumberError(f"pow({x!r}, {_fmt(e)}): the derivative at 0 is infinite")
            return Dual(0.0, (1.0 if e == 1 else 0.0) * x.dual)
        return Dual(a ** e, e * a ** (e - 1) * x.dual)
    if not (_is_real(x) and _is_real(p)):
        raise TypeError(f"pow: expected floats, Duals or Complex numbers, got {type(x).__name__}, {type(p).__name__}")
    x, p = float(x), float(p)
    if x < 0 and p != int(p):
        raise NumberError(f"pow({_fmt(x)}, {_fmt(p)}): negative base with a non-integer exponent is not real (use Complex)")
    if x == 0 and p < 0:
        raise NumberError(f"pow(0, {_fmt(p)}): zero to a negative power")
    return x ** p


_UFUNCS = {
    np.add: operator.add,
    np.subtract: operator.sub,
    np.multiply: operator.mul,
    np.true_divide: operator.truediv,
    np.power: pow,
    np.negative: operator.neg,
    np.positive: operator.pos,
    np.absolute: abs,
    np.sin: sin,
    np.cos: cos,
    np.tan: tan,
    np.exp: exp,
    np.log: log,
    np.sqrt: sqrt,
    np.arctan: atan,
    np.arcsin: asin,
    np.arccos: acos,
    np.arctan2: atan2,
    np.hypot: hypot,
    np.square: lambda a: a * a,
}


# ==================================================================================================
# Derivatives by dual numbers
# ==================================================================================================


def derivative(f: Callable, x: float):
    r"""Exact derivative of ``f`` at ``x`` by dual numbers: :math:`f(x + \varepsilon) = f(x) + f'(x)\varepsilon`.

    Parameters
    ----------
    f : callable
        ``f(x)`` built from ``+ - * / **`` and coursekit.numbers' (or numpy's) functions, so that it
        runs on a :class:`Dual`. It may return one number or a sequence of numbers.
    x : float
        Where to differentiate.

    Returns
    -------
    value, slope : float, float
        ``f(x)`` and ``f'(x)``; for a vector-valued ``f``, two ``(m,)`` arrays.

    Examples
    --------
    >>> derivative(lambda x: x**3 + 2*x, 2.0)
    (12.0, 14.0)
    """
    if isinstance(x, Dual) or not _is_real(x):
        raise NumberError(f"derivative: x must be a float, got {x!r}")
    y = f(Dual(float(x), 1.0))
    if isinstance(y, Dual) or _is_real(y):
        d = Dual._lift(y)
        return d.real, float(d.dual)
    ys = [Dual._lift(_scalar(v, i)) for i, v in enumerate(_flat(y))]
    return np.array([d.real for d in ys]), np.array([float(d.dual) for d in ys])


def _flat(y) -> list:
    if isinstance(y, np.ndarray):
        return list(y.ravel())
    if isinstance(y, (list, tuple)):
        return list(y)
    if isinstance(y, Iterable):
        return list(y)
    raise NumberError(f"f returned {type(y).__name__}; expected a number, a Dual, or a sequence of them")


def _scalar(v, i):
    if isinstance(v, Dual):
        return v
    if _is_real(v):
        return float(v)
    raise NumberError(
        f"output {i} of f is {type(v).__name__} ({v!r}), not a number or a Dual: was a math.* function "
        "used instead of coursekit.numbers' (sin, cos, ...)?"
    )


def jacobian(f: Callable, x: Sequence[float]) -> np.ndarray:
    r"""Exact Jacobian :math:`J_{ij} = \partial f_i / \partial x_j` of ``f`` at ``x`` by dual numbers.

    Every input gets its own infinitesimal, :math:`x_j + \varepsilon_j` with
    :math:`\varepsilon_i\varepsilon_j = 0`; the dual part of output :math:`i` is then the row
    :math:`(\partial f_i/\partial x_j)_j`. One evaluation of ``f`` gives the whole matrix (the dual
    parts are vectors of length n). This is chapter 07's Jacobian without finite differences.

    Parameters
    ----------
    f : callable
        ``f(x) -> sequence of m numbers`` (or one number), where ``x`` is a list of n :class:`Dual`.
        Use coursekit.numbers' (or numpy's) ``sin``, ``cos``, ... inside, not :mod:`math`'s.
    x : (n,) float

    Returns
    -------
    J : (m, n) float
        A one-row matrix when ``f`` returns one number.

    Examples
    --------
    >>> jacobian(lambda a: [a[0] * a[1], a[0] + 2 * a[1]], [3.0, 4.0])
    array([[4., 3.],
           [1., 2.]])
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size == 0:
        raise NumberError(f"jacobian: x must be a non-empty 1-D sequence of floats, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise NumberError(f"jacobian: x contains NaN or infinity at index {int(np.argmax(~np.isfinite(x)))}")
    n = x.size
    eye = np.eye(n)
    xs = [Dual(float(x[j]), eye[j]) for j in range(n)]
    y = f(xs)
    outs = [y] if (isinstance(y, Dual) or _is_real(y)) else _flat(y)
    J = np.zeros((len(outs), n))
    for i, v in enumerate(outs):
        v = _scalar(v, i)
        if isinstance(v, Dual):
            J[i] = v.dual  # a scalar dual part (a Dual built by hand) broadcasts; it means no dependence on x
    return J


# ==================================================================================================
# Complex numbers
# ==================================================================================================


class Complex:
    r"""A complex number :math:`A = a + b\,i` with :math:`i^2 = -1`.

    Operators as on the slides: sum, difference, product :math:`(ac - bd) + (ad + bc)i`, conjugate
    :math:`\bar A = a - bi`, magnitude :math:`|A| = \sqrt{a^2 + b^2}`, inverse
    :math:`A^{-1} = \bar A / |A|^2` and quotient :math:`A/C = A\bar C/|C|^2`. Multiplying by a unit
    complex number :math:`\cos\theta + i\sin\theta` rotates a 2D point by :math:`\theta`.

    Parameters
    ----------
    re, im : float

    Notes
    -----
    Mixes with floats, ints and Python ``complex`` on either side. ``==`` is exact;
    :meth:`isclose` is the tolerant comparison. ``abs(A)`` is the magnitude, as for ``complex``.
    """

    __slots__ = ("re", "im")
    __array_ufunc__ = None  # numpy scalars defer to our reflected operators

    def __init__(self, re=0.0, im=0.0):
        if not (_is_real(re) and _is_real(im)):
            raise NumberError(f"Complex(re, im): both parts must be real numbers, got {re!r}, {im!r}")
        self.re = float(re)
        self.im = float(im)

    @classmethod
    def _from_py(cls, z: complex) -> "Complex":
        return cls(z.real, z.imag)

    @classmethod
    def from_polar(cls, r: float, theta: float) -> "Complex":
        r""":math:`r(\cos\theta + i\sin\theta)`."""
        return cls(r * math.cos(theta), r * math.sin(theta))

    @staticmethod
    def _lift(x) -> "Complex":
        if isinstance(x, Complex):
            return x
        if isinstance(x, complex):
            return Complex(x.real, x.imag)
        if _is_real(x):
            return Complex(float(x), 0.0)
        raise TypeError

    def __complex__(self):
        return complex(self.re, self.im)

    def __repr__(self):
        sign, mag = _signed(self.im)
        return f"Complex({_fmt(self.re)} {sign} {mag}i)"

    __str__ = __repr__

    def __eq__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        return self.re == o.re and self.im == o.im

    def __hash__(self):
        return hash(complex(self.re, self.im))

    def isclose(self, other, rel_tol: float = 1e-9, abs_tol: float = 1e-12) -> bool:
        o = Complex._lift(other)
        return _close(self.re, o.re, rel_tol, abs_tol) and _close(self.im, o.im, rel_tol, abs_tol)

    def __neg__(self):
        return Complex(-self.re, -self.im)

    def __pos__(self):
        return self

    def __add__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        return Complex(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __sub__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        return Complex(self.re - o.re, self.im - o.im)

    def __rsub__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        return o - self

    def __mul__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        a, b, c, d = self.re, self.im, o.re, o.im
        return Complex(a * c - b * d, a * d + b * c)

    __rmul__ = __mul__

    def conjugate(self) -> "Complex":
        r""":math:`\bar A = a - b i`."""
        return Complex(self.re, -self.im)

    def magnitude(self) -> float:
        r""":math:`|A| = \sqrt{a^2 + b^2}`."""
        return math.hypot(self.re, self.im)

    __abs__ = magnitude

    def magnitude_squared(self) -> float:
        r""":math:`A\bar A = a^2 + b^2`."""
        return self.re * self.re + self.im * self.im

    def arg(self) -> float:
        r"""The angle :math:`\operatorname{atan2}(b, a)` in :math:`(-\pi, \pi]`."""
        return math.atan2(self.im, self.re)

    def inverse(self) -> "Complex":
        r""":math:`A^{-1} = \bar A / |A|^2 = \frac{a - bi}{a^2 + b^2}`.

        Raises
        ------
        NumberError
            For 0, which has no inverse.
        """
        m2 = self.magnitude_squared()
        if m2 == 0.0:
            raise NumberError(f"{self!r} has no inverse: its magnitude is 0 (division by zero)")
        return Complex(self.re / m2, -self.im / m2)

    def __truediv__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        m2 = o.magnitude_squared()
        if m2 == 0.0:
            o.inverse()
        a, b, c, d = self.re, self.im, o.re, o.im
        return Complex((a * c + b * d) / m2, (b * c - a * d) / m2)

    def __rtruediv__(self, other):
        try:
            o = Complex._lift(other)
        except TypeError:
            return NotImplemented
        return o / self

    def __pow__(self, p):
        if isinstance(p, int) and not isinstance(p, bool):
            result, base = Complex(1.0, 0.0), (self if p >= 0 else self.inverse())
            for _ in range(abs(p)):
                result = result * base
            return result
        return pow(self, p)

    def rotate(self, point) -> tuple[float, float]:
        r"""Rotate the 2D point :math:`(x, y) \leftrightarrow x + y i` by this number's angle (and scale by its magnitude).

        Parameters
        ----------
        point : (2,) float

        Returns
        -------
        (x', y') : tuple of float
        """
        x, y = (float(v) for v in point)
        p = self * Complex(x, y)
        return (p.re, p.im)

    def exp(self):
        return exp(self)

    def sin(self):
        return sin(self)

    def cos(self):
        return cos(self)

    def sqrt(self):
        return sqrt(self)

    def log(self):
        if self.magnitude_squared() == 0.0:
            raise NumberError("log(0) is undefined")
        return Complex._from_py(cmath.log(complex(self)))


# ==================================================================================================
# Quaternions
# ==================================================================================================


class Quaternion:
    r"""A quaternion :math:`q = w + x\,i + y\,j + z\,k`, scalar first, Hamilton product (:math:`i^2 = j^2 = k^2 = ijk = -1`).

    .. math:: q_1 q_2 = (w_1 w_2 - \vec v_1\cdot\vec v_2,\; w_1\vec v_2 + w_2\vec v_1 + \vec v_1\times\vec v_2)

    A unit quaternion :math:`\cos\frac\theta2 + \hat n\sin\frac\theta2` rotates a vector by
    :math:`\theta` about :math:`\hat n`: :math:`v' = q\,v\,q^*` (active rotation).

    Parameters
    ----------
    w, x, y, z : float
    """

    __slots__ = ("w", "x", "y", "z")
    __array_ufunc__ = None

    def __init__(self, w=1.0, x=0.0, y=0.0, z=0.0):
        for name, v in zip("wxyz", (w, x, y, z)):
            if not _is_real(v):
                raise NumberError(f"Quaternion: component {name} must be a real number, got {v!r}")
        self.w, self.x, self.y, self.z = float(w), float(x), float(y), float(z)

    # --- construction and conversion ---------------------------------------------------------------
    @classmethod
    def from_array(cls, a) -> "Quaternion":
        """From 4 numbers ``(w, x, y, z)``."""
        a = np.asarray(a, dtype=np.float64)
        if a.shape != (4,):
            raise QuaternionError(f"Quaternion.from_array: expected 4 numbers (w, x, y, z), got shape {a.shape}")
        return cls(*a.tolist())

    @classmethod
    def pure(cls, v) -> "Quaternion":
        r"""The pure quaternion :math:`(0, \vec v)` of a 3D vector."""
        x, y, z = (float(c) for c in v)
        return cls(0.0, x, y, z)

    @classmethod
    def from_axis_angle(cls, axis, angle: float) -> "Quaternion":
        r""":math:`q = \cos\frac\theta2 + \hat n\sin\frac\theta2`, the axis normalized here.

        Raises
        ------
        QuaternionError
            For a zero axis.
        """
        n = np.asarray(axis, dtype=np.float64)
        length = float(np.linalg.norm(n))
        if n.shape != (3,) or not np.isfinite(length) or length < 1e-12:
            raise QuaternionError(f"from_axis_angle: axis {np.asarray(axis).tolist()} is not a nonzero 3D vector")
        n = n / length
        s = math.sin(0.5 * angle)
        return cls(math.cos(0.5 * angle), *(s * n).tolist())

    def to_axis_angle(self) -> tuple[np.ndarray, float]:
        r"""Axis and angle of a (normalized here) quaternion, :math:`\theta = 2\operatorname{atan2}(|\vec v|, w) \in [0, 2\pi)`.

        The slides' :math:`\theta = 2\arccos w` is the same in exact arithmetic but loses accuracy near
        :math:`w = \pm 1` (small angles; :math:`\arccos` is flat there) and fails when rounding makes
        :math:`|w|` a hair above 1; ``atan2`` of the vector length and :math:`w` is exact everywhere.
        For the identity (no axis) the axis returned is ``(1, 0, 0)`` with angle 0.
        """
        q = self.normalized()
        v = np.array([q.x, q.y, q.z])
        s = float(np.linalg.norm(v))
        if s < 1e-15:
            return np.array([1.0, 0.0, 0.0]), 0.0
        return v / s, 2.0 * math.atan2(s, q.w)

    def to_array(self) -> np.ndarray:
        """``(4,)`` array ``(w, x, y, z)``."""
        return np.array([self.w, self.x, self.y, self.z])

    @property
    def vector(self) -> np.ndarray:
        r"""The vector part :math:`\vec v = (x, y, z)`."""
        return np.array([self.x, self.y, self.z])

    def __iter__(self):
        return iter((self.w, self.x, self.y, self.z))

    def __repr__(self):
        terms = [_fmt(self.w)]
        for c, unit in ((self.x, "i"), (self.y, "j"), (self.z, "k")):
            sign, mag = _signed(c)
            terms.append(f"{sign} {mag}{unit}")
        return "Quaternion(" + " ".join(terms) + ")"

    __str__ = __repr__

    def _inner(self):
        return " ".join([_fmt(self.w)] + [f"{s} {m}{u}" for (s, m), u in zip((_signed(self.x), _signed(self.y), _signed(self.z)), "ijk")])

    # --- comparison --------------------------------------------------------------------------------
    @staticmethod
    def _lift(x) -> "Quaternion":
        if isinstance(x, Quaternion):
            return x
        if _is_real(x):
            return Quaternion(float(x), 0.0, 0.0, 0.0)
        raise TypeError

    def __eq__(self, other):
        try:
            o = Quaternion._lift(other)
        except TypeError:
            return NotImplemented
        return tuple(self) == tuple(o)

    def __hash__(self):
        return hash(tuple(self))

    def isclose(self, other, rel_tol: float = 1e-9, abs_tol: float = 1e-12) -> bool:
        o = Quaternion._lift(other)
        return all(_close(a, b, rel_tol, abs_tol) for a, b in zip(self, o))

    # --- arithmetic --------------------------------------------------------------------------------
    def __neg__(self):
        return Quaternion(-self.w, -self.x, -self.y, -self.z)

    def __pos__(self):
        return self

    def __add__(self, other):
        try:
            o = Quaternion._lift(other)
        except TypeError:
            return NotImplemented
        return Quaternion(*(a + b for a, b in zip(self, o)))

    __radd__ = __add__

    def __sub__(self, other):
        try:
            o = Quaternion._lift(other)
        except TypeError:
            return NotImplemented
        return Quaternion(*(a - b for a, b in zip(self, o)))

    def __rsub__(self, other):
        try:
            o = Quaternion._lift(other)
        except TypeError:
            return NotImplemented
        return o - self

    def __mul__(self, other):
        if _is_real(other):
            s = float(other)
            return Quaternion(self.w * s, self.x * s, self.y * s, self.z * s)
        if not isinstance(other, Quaternion):
            return NotImplemented
        w1, x1, y1, z1 = self
        w2, x2, y2, z2 = other
        return Quaternion(
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        )

    def __rmul__(self, other):
        if _is_real(other):
            return self * other
        return NotImplemented

    def conjugate(self) -> "Quaternion":
        r""":math:`q^* = w - \vec v`."""
        return Quaternion(self.w, -self.x, -self.y, -self.z)

    def dot(self, other: "Quaternion") -> float:
        """Four-dimensional dot product."""
        return sum(a * b for a, b in zip(self, other))

    def norm(self) -> float:
        r""":math:`\lVert q\rVert = \sqrt{q q^*} = \sqrt{w^2 + x^2 + y^2 + z^2}`."""
        return math.sqrt(self.dot(self))

    magnitude = norm
    __abs__ = norm

    def is_unit(self, tol: float = 1e-9) -> bool:
        return abs(self.norm() - 1.0) <= tol

    def normalized(self) -> "Quaternion":
        """:math:`q / \\lVert q \\rVert`.

        Raises
        ------
        QuaternionError
            For a zero quaternion.
        """
        n = self.norm()
        if n < 1e-12:
            raise QuaternionError(f"{self!r} has zero length and cannot be normalized (it encodes no rotation)")
        return self * (1.0 / n)

    def inverse(self) -> "Quaternion":
        r""":math:`q^{-1} = q^* / \lVert q\rVert^2`.

        Raises
        ------
        NumberError
            For the zero quaternion.
        """
        n2 = self.dot(self)
        if n2 == 0.0:
            raise NumberError(f"{self!r} has no inverse: it is zero")
        return self.conjugate() * (1.0 / n2)

    def __truediv__(self, other):
        if _is_real(other):
            if float(other) == 0.0:
                raise NumberError(f"{self!r} / 0: division by zero")
            return self * (1.0 / float(other))
        if isinstance(other, Quaternion):
            return self * other.inverse()
        return NotImplemented

    def __rtruediv__(self, other):
        if _is_real(other):
            return Quaternion._lift(other) * self.inverse()
        return NotImplemented

    def rotate(self, v) -> np.ndarray:
        r"""Rotate the 3D vector ``v`` by this (normalized here) quaternion: :math:`v' = q\,(0, v)\,q^*`.

        Returns
        -------
        v_new : (3,) float
        """
        q = self.normalized()
        p = q * Quaternion.pure(v) * q.conjugate()
        return p.vector


# ==================================================================================================
# Dual quaternions
# ==================================================================================================


class DualQuaternion:
    r"""A dual quaternion :math:`\hat Q = q + \varepsilon r`: a dual number whose parts are quaternions.

    Product: :math:`(q_1 + \varepsilon r_1)(q_2 + \varepsilon r_2) = q_1 q_2 + \varepsilon(q_1 r_2 + r_1 q_2)`
    (it applies the right factor first, as matrices do). A *unit* dual quaternion (:math:`\lVert q\rVert=1`
    and :math:`q\cdot r = 0`) encodes a rigid transform: rotation :math:`q`, translation
    :math:`t = 2\,r\,q^*`, i.e. :math:`r = \tfrac12 t\,q` (:math:`t` a pure quaternion).

    Parameters
    ----------
    real, dual : Quaternion or 4 floats ``(w, x, y, z)``
        The real part :math:`q` and the dual part :math:`r` (default 0).

    Notes
    -----
    ``==`` is exact; :meth:`isclose` is tolerant; :meth:`same_transform` also accepts :math:`-\hat Q`,
    which encodes the same rigid transform.
    """

    __slots__ = ("real", "dual")
    __array_ufunc__ = None

    def __init__(self, real=None, dual=None):
        self.real = self._quat(real, "real", Quaternion(1.0, 0.0, 0.0, 0.0))
        self.dual = self._quat(dual, "dual", Quaternion(0.0, 0.0, 0.0, 0.0))

    @staticmethod
    def _quat(q, name, default) -> Quaternion:
        if q is None:
            return default
        if isinstance(q, Quaternion):
            return q
        a = np.asarray(q, dtype=np.float64)
        if a.shape != (4,) or not np.all(np.isfinite(a)):
            raise DualQuaternionError(
                f"DualQuaternion: the {name} part must be a Quaternion or 4 finite floats (w, x, y, z), got {np.asarray(q).tolist()}"
            )
        return Quaternion(*a.tolist())

    # --- construction and conversion ---------------------------------------------------------------
    @classmethod
    def from_array(cls, a) -> "DualQuaternion":
        """From 8 floats: real ``(w, x, y, z)`` then dual ``(w, x, y, z)``, as in :mod:`coursekit.transforms`."""
        a = np.asarray(a, dtype=np.float64)
        if a.shape != (8,):
            raise DualQuaternionError(f"DualQuaternion.from_array: expected 8 numbers, got shape {a.shape}")
        return cls(a[:4], a[4:])

    def to_array(self) -> np.ndarray:
        """``(8,)`` array, real part first."""
        return np.concatenate([self.real.to_array(), self.dual.to_array()])

    @classmethod
    def from_rotation_translation(cls, rotation, translation) -> "DualQuaternion":
        r"""Unit dual quaternion of "rotate by :math:`q`, then translate by :math:`t`": :math:`\hat Q = q + \varepsilon\,\tfrac12 t\,q`.

        Parameters
        ----------
        rotation : Quaternion or (4,) float
            Normalized here.
        translation : (3,) float

        Raises
        ------
        QuaternionError
            For a zero rotation quaternion.
        """
        q = cls._quat(rotation, "rotation", None).normalized()
        t = Quaternion.pure(translation)
        return cls(q, 0.5 * (t * q))

    @classmethod
    def from_translation(cls, translation) -> "DualQuaternion":
        r""":math:`1 + \varepsilon\,\tfrac12 t`."""
        return cls.from_rotation_translation(Quaternion(), translation)

    def to_rotation_translation(self) -> tuple[Quaternion, np.ndarray]:
        r"""Rotation :math:`q` and translation :math:`t = 2\,r\,q^*` of a unit dual quaternion.

        Raises
        ------
        DualQuaternionError
            If this dual quaternion is not unit (call :meth:`normalized` first).
        """
        self._require_unit("to_rotation_translation")
        t = 2.0 * (self.dual * self.real.conjugate())
        return self.real, t.vector

    @classmethod
    def from_matrix(cls, m) -> "DualQuaternion":
        """From a rigid 4x4 matrix (rotation and translation only).

        Raises
        ------
        DualQuaternionError
            If ``m`` is not a rigid 4x4 transform (scale, shear, a mirror, or a bad last row).
        """
        m = np.asarray(m, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise DualQuaternionError(f"from_matrix: expected a finite 4x4 matrix, got shape {m.shape}")
        R = m[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0 or not np.allclose(m[3], [0, 0, 0, 1]):
            raise DualQuaternionError(
                "from_matrix: the matrix is not rigid (its 3x3 block is not a rotation, or its last row is "
                "not 0 0 0 1); a dual quaternion cannot carry scale or shear"
            )
        # Shepperd's method: pivot on the largest of w, x, y, z for accuracy.
        tr = np.trace(R)
        cand = [tr, R[0, 0], R[1, 1], R[2, 2]]
        i = int(np.argmax(cand))
        if i == 0:
            s = 2.0 * math.sqrt(1.0 + tr)
            q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
        elif i == 1:
            s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
            q = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
        elif i == 2:
            s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
            q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s)
        else:
            s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
            q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s)
        q = Quaternion(*(float(c) for c in q))
        if q.w < 0:
            q = -q
        return cls.from_rotation_translation(q, m[:3, 3])

    def to_matrix(self) -> np.ndarray:
        """The rigid 4x4 matrix of a unit dual quaternion.

        Raises
        ------
        DualQuaternionError
            If not unit.
        """
        q, t = self.to_rotation_translation()
        w, x, y, z = q
        m = np.eye(4)
        m[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
        m[:3, 3] = t
        return m

    def __repr__(self):
        return f"DualQuaternion(({self.real._inner()}) + ({self.dual._inner()})ε)"

    __str__ = __repr__

    # --- comparison --------------------------------------------------------------------------------
    @staticmethod
    def _lift(x) -> "DualQuaternion":
        if isinstance(x, DualQuaternion):
            return x
        if isinstance(x, Quaternion):
            return DualQuaternion(x, Quaternion(0.0, 0.0, 0.0, 0.0))
        if _is_real(x):
            return DualQuaternion(Quaternion(float(x), 0, 0, 0), Quaternion(0.0, 0.0, 0.0, 0.0))
        raise TypeError

    def __eq__(self, other):
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return self.real == o.real and self.dual == o.dual

    def __hash__(self):
        return hash((tuple(self.real), tuple(self.dual)))

    def isclose(self, other, rel_tol: float = 1e-9, abs_tol: float = 1e-12) -> bool:
        o = DualQuaternion._lift(other)
        return self.real.isclose(o.real, rel_tol, abs_tol) and self.dual.isclose(o.dual, rel_tol, abs_tol)

    def same_transform(self, other, abs_tol: float = 1e-9) -> bool:
        r"""Whether ``other`` encodes the same rigid transform: :math:`\hat Q` or :math:`-\hat Q` (the double cover)."""
        o = DualQuaternion._lift(other)
        return self.isclose(o, 0.0, abs_tol) or self.isclose(-o, 0.0, abs_tol)

    # --- arithmetic --------------------------------------------------------------------------------
    def __neg__(self):
        return DualQuaternion(-self.real, -self.dual)

    def __pos__(self):
        return self

    def __add__(self, other):
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return DualQuaternion(self.real + o.real, self.dual + o.dual)

    __radd__ = __add__

    def __sub__(self, other):
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return DualQuaternion(self.real - o.real, self.dual - o.dual)

    def __rsub__(self, other):
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return o - self

    def __mul__(self, other):
        if _is_real(other):
            return DualQuaternion(self.real * other, self.dual * other)
        if isinstance(other, Dual):
            # a dual scalar (a + b e) times (q + e r) = a q + e (a r + b q)
            if np.ndim(other.dual) != 0:
                return NotImplemented
            return DualQuaternion(self.real * other.real, self.dual * other.real + self.real * other.dual)
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return DualQuaternion(self.real * o.real, self.real * o.dual + self.dual * o.real)

    def __rmul__(self, other):
        if _is_real(other) or isinstance(other, Dual):
            return self * other  # scalars commute with dual quaternions
        try:
            o = DualQuaternion._lift(other)
        except TypeError:
            return NotImplemented
        return o * self

    def inverse(self) -> "DualQuaternion":
        r""":math:`\hat Q^{-1} = q^{-1} - \varepsilon\,q^{-1} r\,q^{-1}`; for a unit one this is :math:`\hat Q^*`.

        Raises
        ------
        DualQuaternionError
            If the real part is zero (then no inverse exists, as for dual numbers).
        """
        if self.real.dot(self.real) == 0.0:
            raise DualQuaternionError(f"{self!r} has no inverse: its real part is zero")
        qi = self.real.inverse()
        return DualQuaternion(qi, -(qi * self.dual * qi))

    def __truediv__(self, other):
        if _is_real(other):
            if float(other) == 0.0:
                raise NumberError(f"{self!r} / 0: division by zero")
            return self * (1.0 / float(other))
        if isinstance(other, (DualQuaternion, Quaternion)):
            return self * DualQuaternion._lift(other).inverse()
        return NotImplemented

    # --- the three conjugates ----------------------------------------------------------------------
    def quaternion_conjugate(self) -> "DualQuaternion":
        r""":math:`\hat Q^* = q^* + \varepsilon r^*`; the inverse of a unit dual quaternion; :math:`(AB)^* = B^*A^*`."""
        return DualQuaternion(self.real.conjugate(), self.dual.conjugate())

    conjugate = quaternion_conjugate

    def dual_conjugate(self) -> "DualQuaternion":
        r""":math:`\bar Q = q - \varepsilon r`, the dual-number conjugate."""
        return DualQuaternion(self.real, -self.dual)

    def combined_conjugate(self) -> "DualQuaternion":
        r""":math:`\bar Q^* = q^* - \varepsilon r^*`; a point moves by :math:`\hat Q\,(1 + \varepsilon p)\,\bar Q^*`."""
        return DualQuaternion(self.real.conjugate(), -self.dual.conjugate())

    # --- norm and unit -----------------------------------------------------------------------------
    def norm(self) -> Dual:
        r"""The dual-number norm :math:`\lVert\hat Q\rVert = \sqrt{\hat Q\hat Q^*} = \lVert q\rVert + \varepsilon\,\frac{q\cdot r}{\lVert q\rVert}`.

        Raises
        ------
        DualQuaternionError
            If the real part is zero.
        """
        n = self.real.norm()
        if n == 0.0:
            raise DualQuaternionError(f"{self!r}: zero real part, the norm is not defined")
        return Dual(n, self.real.dot(self.dual) / n)

    def magnitude(self) -> float:
        r"""As for every dual number, the magnitude is the real part's: :math:`\lVert q\rVert`."""
        return self.real.norm()

    def is_unit(self, tol: float = 1e-9) -> bool:
        r"""Unit means :math:`\lVert\hat Q\rVert = 1`: :math:`\lVert q\rVert = 1` **and** :math:`q\cdot r = 0`.

        (The slides name only the first condition; without the second, :math:`2rq^*` is not a pure
        quaternion, i.e. not a translation.)
        """
        return abs(self.real.norm() - 1.0) <= tol and abs(self.real.dot(self.dual)) <= tol

    def normalized(self) -> "DualQuaternion":
        r""":math:`\hat Q / \lVert\hat Q\rVert = \frac{q}{\lVert q\rVert} + \varepsilon\left(\frac{r}{\lVert q\rVert} - \frac{q\cdot r}{\lVert q\rVert^3}q\right)`.

        Raises
        ------
        DualQuaternionError
            For a zero real part (e.g. a blend of two antipodal influences).
        """
        n = self.real.norm()
        if n < 1e-12:
            raise DualQuaternionError(
                f"{self!r}: the real part is zero, so it cannot be normalized (encodes no transform)"
            )
        q = self.real * (1.0 / n)
        r = self.dual * (1.0 / n)
        return DualQuaternion(q, r - q * q.dot(r))

    def _require_unit(self, what: str):
        if not self.is_unit(1e-6):
            raise DualQuaternionError(
                f"{what}: {self!r} is not a unit dual quaternion (|q| = {self.real.norm():.6g}, "
                f"q·r = {self.real.dot(self.dual):.3g}); call .normalized() first"
            )

    # --- acting on points --------------------------------------------------------------------------
    def transform_point(self, p) -> np.ndarray:
        r"""Move a point by a unit dual quaternion: :math:`1 + \varepsilon p' = \hat Q\,(1 + \varepsilon p)\,\bar Q^*`.

        Returns
        -------
        p_new : (3,) float

        Raises
        ------
        DualQuaternionError
            If not unit.
        """
        self._require_unit("transform_point")
        P = DualQuaternion(Quaternion(), Quaternion.pure(p))
        out = self * P * self.combined_conjugate()
        return out.dual.vector

    def transform_vector(self, v) -> np.ndarray:
        """Rotate a direction (a normal) by the rotation part only."""
        self._require_unit("transform_vector")
        return self.real.rotate(v)

    # --- interpolation and blending ----------------------------------------------------------------
    def screw(self) -> tuple[float, np.ndarray, float, np.ndarray]:
        r"""Screw parameters of a unit dual quaternion: angle :math:`\theta`, axis :math:`\hat n`, pitch :math:`d` (slide along the axis) and moment :math:`\vec m`.

        A rigid motion is a rotation by :math:`\theta` about a line with direction :math:`\hat n` and moment
        :math:`\vec m` together with a slide by :math:`d` along it (Chasles' theorem). For a pure
        translation, :math:`\theta = 0`, :math:`\hat n = t/|t|`, :math:`d = |t|`, :math:`\vec m = 0`.
        """
        self._require_unit("screw")
        q, t = self.to_rotation_translation()
        if q.w < 0:
            q = -q
        s = float(np.linalg.norm(q.vector))
        theta = 2.0 * math.atan2(s, q.w)
        if s < 1e-9:
            d = float(np.linalg.norm(t))
            n = t / d if d > 1e-15 else np.array([1.0, 0.0, 0.0])
            return 0.0, n, d, np.zeros(3)
        n = q.vector / s
        d = float(t @ n)
        m = 0.5 * (np.cross(t, n) + (t - d * n) / math.tan(0.5 * theta))
        return theta, n, d, m

    @classmethod
    def from_screw(cls, theta: float, n, d: float, m) -> "DualQuaternion":
        r"""The unit dual quaternion of a screw motion: :math:`\cos\frac{\hat\theta}2 + \hat{\mathbf n}\sin\frac{\hat\theta}2` with dual angle :math:`\hat\theta = \theta + \varepsilon d` and dual axis :math:`\hat{\mathbf n} = \hat n + \varepsilon\vec m`."""
        n = np.asarray(n, dtype=float)
        m = np.asarray(m, dtype=float)
        c, s = math.cos(0.5 * theta), math.sin(0.5 * theta)
        real = Quaternion(c, *(s * n))
        dual = Quaternion(-0.5 * d * s, *(s * m + 0.5 * d * c * n))
        return cls(real, dual)

    def power(self, tau: float) -> "DualQuaternion":
        r""":math:`\hat Q^\tau`: the same screw, :math:`\tau` of the way (angle and slide times :math:`\tau`)."""
        theta, n, d, m = self.screw()
        return DualQuaternion.from_screw(tau * theta, n, tau * d, m)

    @staticmethod
    def sclerp(a: "DualQuaternion", b: "DualQuaternion", t: float) -> "DualQuaternion":
        r"""Screw linear interpolation :math:`a\,(a^* b)^t`, the short way round.

        Constant speed along a screw from ``a`` (``t = 0``) to ``b`` (``t = 1``). If the real parts have a
        negative dot product, ``-b`` (the same transform) is used so the motion takes the short way.

        Raises
        ------
        DualQuaternionError
            If ``a`` or ``b`` is not unit.
        """
        a._require_unit("sclerp (a)")
        b._require_unit("sclerp (b)")
        if a.real.dot(b.real) < 0:
            b = -b
        return a * (a.quaternion_conjugate() * b).power(t)

    @staticmethod
    def blend(dqs: Sequence["DualQuaternion"], weights: Sequence[float], pivot: int | None = None) -> "DualQuaternion":
        r"""Dual quaternion linear blending, :math:`\operatorname{normalize}\left(\sum_i w_i\,\sigma_i \hat Q_i\right)`.

        The sign check (antipodality): :math:`\hat Q` and :math:`-\hat Q` are the same transform, but
        adding :math:`-\hat Q` to a blend cancels instead of averaging. So each influence gets
        :math:`\sigma_i = \operatorname{sign}(q_i \cdot q_p)` against a pivot influence :math:`p`, by
        default the one with the largest weight (it dominates the result, so it is the one whose
        hemisphere the result should be in).

        Raises
        ------
        DualQuaternionError
            If an input is not unit, or the blend has a zero real part.
        NumberError
            If the lists differ in length or are empty.
        """
        dqs = list(dqs)
        w = [float(x) for x in weights]
        if len(dqs) != len(w) or not dqs:
            raise NumberError(f"blend: {len(dqs)} dual quaternions but {len(w)} weights; give one weight each (at least one)")
        for i, d in enumerate(dqs):
            d._require_unit(f"blend (influence {i})")
        p = int(np.argmax(w)) if pivot is None else pivot
        total = DualQuaternion(Quaternion(0, 0, 0, 0), Quaternion(0, 0, 0, 0))
        for d, wi in zip(dqs, w):
            sign = -1.0 if d.real.dot(dqs[p].real) < 0 else 1.0
            total = total + d * (sign * wi)
        return total.normalized()
