"""The grader's side of the worker protocol: framed messages read with a deadline, and a
restricted unpickler, because whatever the worker sends may have been forged by a student's code.

Unpickling can run code: a forged pickle could call ``os.system``. :func:`safe_loads` only lets a
pickle name numpy's array and scalar constructors, a few builtins and classes defined in coursekit;
anything else is refused with :class:`pickle.UnpicklingError`.
"""

from __future__ import annotations

import io
import os
import pickle
import select
import time

__all__ = ["safe_loads", "FrameReader", "TIMEOUT", "CLOSED"]

TIMEOUT = object()
CLOSED = object()

_ALLOWED = {
    ("builtins", "complex"),
    ("builtins", "set"),
    ("builtins", "frozenset"),
    ("builtins", "slice"),
    ("builtins", "range"),
    ("builtins", "bytearray"),
    ("collections", "OrderedDict"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
}


class _Restricted(pickle.Unpickler):
    def __init__(self, data: bytes, allow_values: bool):
        super().__init__(io.BytesIO(data))
        self._allow_values = allow_values

    def find_class(self, module: str, name: str):
        if self._allow_values:
            if (module, name) in _ALLOWED:
                return super().find_class(module, name)
            if module == "numpy.dtypes" and name.endswith("DType"):
                return super().find_class(module, name)
            if module == "coursekit" or module.startswith("coursekit."):
                obj = super().find_class(module, name)
                if isinstance(obj, type) and getattr(obj, "__module__", "").startswith("coursekit"):
                    return obj
        raise pickle.UnpicklingError(f"{module}.{name}")


def safe_loads(data: bytes, allow_values: bool = True):
    """Unpickle ``data`` allowing only plain data, numpy arrays/scalars and coursekit classes."""
    return _Restricted(data, allow_values).load()


class FrameReader:
    """Reads ``(8-byte length, pickle)`` frames from a pipe, each within a deadline."""

    def __init__(self, fileobj, max_bytes: int):
        self._fd = fileobj.fileno()
        os.set_blocking(self._fd, False)
        self._buf = bytearray()
        self._max = max_bytes
        self._closed = False

    def _fill(self, deadline: float) -> bool:
        """Read what is available before ``deadline``; False on timeout."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        ready, _, _ = select.select([self._fd], [], [], remaining)
        if not ready:
            return False
        try:
            chunk = os.read(self._fd, 1 << 20)
        except BlockingIOError:
            return True
        if not chunk:
            self._closed = True
        self._buf += chunk
        return True

    def read(self, deadline: float):
        """The next message, or ``TIMEOUT``, or ``CLOSED`` (the worker exited or sent garbage)."""
        while True:
            if len(self._buf) >= 8:
                size = int.from_bytes(self._buf[:8], "big")
                if size > self._max:
                    return CLOSED
                if len(self._buf) >= 8 + size:
                    data = bytes(self._buf[8 : 8 + size])
                    del self._buf[: 8 + size]
                    try:
                        return safe_loads(data, allow_values=False)
                    except Exception:  # noqa: BLE001 - a forged or truncated frame
                        return CLOSED
            if self._closed:
                return CLOSED
            if not self._fill(deadline):
                return TIMEOUT
