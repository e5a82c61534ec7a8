"""The default comparison of a student's answer with the expected one, and short value summaries.

:func:`compare_values` walks both values together: numbers and float arrays are compared with
``numpy.isclose`` (the task's ``atol``/``rtol``, NaN equal to NaN), bools, ints, strings and None by
equality, tuples/lists/dicts item by item, and objects (such as :class:`coursekit.Pose`) field by
field. A mismatch raises :class:`Mismatch`, whose message says where (``result[1].rotation[2, 0]``),
what was expected and what came back, and, for arrays, the largest difference and its index.
"""

from __future__ import annotations

import dataclasses
import numbers
from typing import Any

import numpy as np

__all__ = ["Mismatch", "Raises", "compare_values", "summarize"]


class Mismatch(AssertionError):
    """The student's value differs from the expected one; the message says where and how."""


class Raises:
    """An expected value meaning "the function must raise this exception type" (for bad-input cases).

    ``Case(args=(...), expected=Raises(PoseError), label="zero scale")``. Matched by class name along
    the raised exception's MRO, so that it works across the grader's process boundary.
    """

    def __init__(self, exc_type: type[BaseException] | str):
        self.name = exc_type if isinstance(exc_type, str) else exc_type.__name__

    def __repr__(self) -> str:
        return f"Raises({self.name})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Raises) and other.name == self.name


def summarize(value: Any, limit: int = 160) -> str:
    """A one-line description of ``value``: small arrays in full, large ones by shape, dtype and range."""
    try:
        if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype != object:
            value = value.item()
        if isinstance(value, np.ndarray):
            return _summarize_array(value, limit)
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, float):
            text = f"{value:.6g}"
            return text + ".0" if text.lstrip("-").isdigit() else text
        if isinstance(value, complex):
            return f"({value.real:.6g}{value.imag:+.6g}j)"
        if isinstance(value, (bool, numbers.Number)):
            return _short(repr(value), limit)
        if isinstance(value, (list, tuple)):
            inner = ", ".join(summarize(v, 60) for v in value[:4])
            more = ", ..." if len(value) > 4 else ""
            open_, close = ("[", "]") if isinstance(value, list) else ("(", ",)" if len(value) == 1 else ")")
            return _short(f"{open_}{inner}{more}{close}", limit)
        if isinstance(value, dict):
            items = list(value.items())
            inner = ", ".join(f"{k!r}: {summarize(v, 60)}" for k, v in items[:4])
            return _short("{" + inner + (", ..." if len(items) > 4 else "") + "}", limit)
        return _short(repr(value), limit)
    except Exception:  # a student's object whose repr raises must not break the report
        return f"<{type(value).__name__} object>"


def _short(text: str, limit: int) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _summarize_array(a: np.ndarray, limit: int) -> str:
    if a.size <= 12 and a.dtype != object:
        with np.printoptions(precision=4, suppress=True, threshold=12):
            text = np.array2string(a, separator=", ")
        if len(" ".join(text.split())) <= limit:
            return _short(f"array({text})", limit)
    desc = f"array of shape {a.shape}, dtype {a.dtype}"
    if a.size and np.issubdtype(a.dtype, np.number) and not np.issubdtype(a.dtype, np.complexfloating):
        finite = a[np.isfinite(a)]
        if finite.size:
            desc += f", values {finite.min():.4g} .. {finite.max():.4g}"
        if finite.size < a.size:
            desc += f", {a.size - finite.size} NaN/inf"
    return _short(desc, limit)


def _index(idx: tuple) -> str:
    return "[" + ", ".join(str(int(i)) for i in idx) + "]"


def _is_numeric_scalar(x: Any) -> bool:
    return isinstance(x, (numbers.Number, np.number)) and not isinstance(x, (bool, np.bool_))


def _fields(obj: Any) -> dict[str, Any] | None:
    """An object's data fields by name (dataclass fields, __slots__ or __dict__), or None."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    slots = [s for cls in type(obj).__mro__ for s in getattr(cls, "__slots__", ()) if s not in ("__dict__", "__weakref__")]
    found = {s: getattr(obj, s) for s in slots if hasattr(obj, s)}
    if hasattr(obj, "__dict__"):
        found.update({k: v for k, v in vars(obj).items() if not k.startswith("__")})
    return found or None


def compare_values(expected: Any, actual: Any, atol: float = 1e-8, rtol: float = 1e-6, where: str = "result") -> None:
    """Raise :class:`Mismatch` unless ``actual`` matches ``expected`` (see the module docstring).

    Parameters
    ----------
    expected, actual
        The reference answer and the student's.
    atol, rtol : float
        Entries match when :math:`|a - e| \\le atol + rtol\\,|e|` (``numpy.isclose``).
    where : str
        The name of the value in messages; nested items extend it (``result[0]``, ``result.scale``).
    """
    # float-like expectations: arrays of numbers and non-integer numeric scalars
    if isinstance(expected, np.ndarray) and expected.dtype != object or _is_numeric_scalar(expected):
        _compare_numeric(expected, actual, atol, rtol, where)
        return
    if isinstance(expected, (bool, np.bool_)):
        if not isinstance(actual, (bool, np.bool_)) and not (
            isinstance(actual, np.ndarray) and actual.shape == () and actual.dtype == bool
        ):
            raise Mismatch(f"{where}: expected a bool ({bool(expected)}), got {type(actual).__name__} {summarize(actual)}")
        if bool(actual) != bool(expected):
            raise Mismatch(f"{where}: expected {bool(expected)}, got {bool(actual)}")
        return
    if expected is None or isinstance(expected, (str, bytes)):
        if not (type(actual) is type(expected) and actual == expected):
            raise Mismatch(f"{where}: expected {summarize(expected)}, got {summarize(actual)}")
        return
    if isinstance(expected, (list, tuple)):
        if isinstance(actual, np.ndarray) and all(_is_numeric_scalar(e) for e in expected):
            _compare_numeric(np.asarray(expected), actual, atol, rtol, where)
            return
        if not isinstance(actual, (list, tuple)):
            raise Mismatch(f"{where}: expected a {type(expected).__name__} of {len(expected)} items, got {type(actual).__name__} {summarize(actual)}")
        if len(actual) != len(expected):
            raise Mismatch(f"{where}: expected {len(expected)} items, got {len(actual)}")
        for i, (e, a) in enumerate(zip(expected, actual)):
            compare_values(e, a, atol, rtol, f"{where}[{i}]")
        return
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            raise Mismatch(f"{where}: expected a dict with keys {sorted(map(str, expected))}, got {type(actual).__name__}")
        missing = [k for k in expected if k not in actual]
        extra = [k for k in actual if k not in expected]
        if missing or extra:
            raise Mismatch(f"{where}: keys differ: missing {missing}, unexpected {extra}")
        for k in expected:
            compare_values(expected[k], actual[k], atol, rtol, f"{where}[{k!r}]")
        return
    fields = _fields(expected)
    if fields is not None:
        if not isinstance(actual, type(expected)):
            raise Mismatch(f"{where}: expected a {type(expected).__name__}, got {type(actual).__name__} {summarize(actual)}")
        got = _fields(actual) or {}
        for name, value in fields.items():
            if name not in got:
                raise Mismatch(f"{where}: the {type(expected).__name__} has no field {name!r}")
            compare_values(value, got[name], atol, rtol, f"{where}.{name}")
        return
    try:
        same = bool(expected == actual)
    except Exception as exc:  # noqa: BLE001 - any failure to compare is a mismatch, reported
        raise Mismatch(f"{where}: cannot compare {type(actual).__name__} with the expected {type(expected).__name__} ({exc})") from None
    if not same:
        raise Mismatch(f"{where}: expected {summarize(expected)}, got {summarize(actual)}")


def _compare_numeric(expected: Any, actual: Any, atol: float, rtol: float, where: str) -> None:
    e = np.asarray(expected)
    integer = np.issubdtype(e.dtype, np.integer) or e.dtype == bool
    kind = "an integer" if integer else "a number"
    if isinstance(actual, (str, bytes, dict)) or actual is None:
        what = f"{kind}" if e.ndim == 0 else f"an array of shape {e.shape}"
        raise Mismatch(f"{where}: expected {what}, got {type(actual).__name__} {summarize(actual)}")
    try:
        a = np.asarray(actual)
        if a.dtype == object:
            a = a.astype(np.complex128 if np.iscomplexobj(e) else np.float64)
    except Exception:  # noqa: BLE001 - ragged lists, objects that are not numbers
        raise Mismatch(
            f"{where}: expected {'an array of shape ' + str(e.shape) if e.ndim else kind}, got {type(actual).__name__} "
            f"{summarize(actual)} that is not convertible to numbers"
        ) from None
    if not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        raise Mismatch(f"{where}: expected numbers, got {summarize(actual)} (dtype {a.dtype})")
    if a.shape != e.shape:
        if e.ndim == 0:
            raise Mismatch(f"{where}: expected a single number, got an array of shape {a.shape}")
        raise Mismatch(f"{where}: shape mismatch: expected shape {e.shape}, got {a.shape}")
    if integer:
        bad = a != e
    else:
        with np.errstate(invalid="ignore", over="ignore"):
            bad = ~np.isclose(a, e, atol=atol, rtol=rtol, equal_nan=True)
    if not np.any(bad):
        return
    if e.ndim == 0:
        diff = abs(complex(a) - complex(e)) if np.iscomplexobj(a) or np.iscomplexobj(e) else abs(float(a) - float(e))
        tol = "" if integer else f"; difference {diff:.3g}, tolerance atol={atol:g}, rtol={rtol:g}"
        raise Mismatch(f"{where}: expected {summarize(e)}, got {summarize(a)}{tol}")
    with np.errstate(invalid="ignore", over="ignore"):
        diff = np.abs(a.astype(np.complex128 if np.iscomplexobj(a) or np.iscomplexobj(e) else np.float64) - e)
    # NaN where a number was expected (or the reverse) counts as the worst difference
    nan_mismatch = bad & ~np.isfinite(diff)
    if np.any(nan_mismatch):
        idx = tuple(np.argwhere(nan_mismatch)[0])
        largest = "not comparable (NaN or infinity)"
    else:
        masked = np.where(bad, diff, -np.inf)
        idx = np.unravel_index(int(np.argmax(masked)), e.shape)
        largest = f"{float(diff[idx]):.3g}"
    count = int(np.count_nonzero(bad))
    tol = "exactly" if integer else f"by more than atol={atol:g} + rtol={rtol:g} x |expected|"
    raise Mismatch(
        f"{where}: {count} of {e.size} entries differ ({tol}); largest difference {largest} at {_index(idx)}: "
        f"expected {summarize(e[idx])}, got {summarize(a[idx])}"
    )
