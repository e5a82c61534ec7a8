"""The grader's kernel launcher: ``python -m coursekit.grading.kernel -f CONNECTION_FILE``.

An ordinary IPython kernel, started inside :mod:`coursekit.grading.sandbox` limits, whose
``sys.stdout``/``sys.stderr`` stop forwarding text after a cap (so that 100 MB of printing costs
the grader nothing).
"""

from __future__ import annotations

import sys

__all__ = ["main"]


class _CappedStream:
    """Forwards writes to ``stream`` until ``limit`` characters, then drops them with one notice."""

    def __init__(self, stream, limit: int):
        self._stream = stream
        self._left = int(limit)
        self._noted = False

    def write(self, text):
        n = len(text)
        if self._left <= 0:
            if not self._noted:
                self._noted = True
                self._stream.write("\n[output truncated by the grader]\n")
            return n
        if n > self._left:
            text = text[: self._left]
        self._left -= len(text)
        self._stream.write(text)
        return n

    def writelines(self, lines):
        for line in lines:
            self.write(line)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def main(argv=None) -> None:
    from .sandbox import enter

    cfg = enter() or {}
    # no debugger while grading; importing debugpy is a third of the kernel's start-up time
    sys.modules.setdefault("debugpy", None)
    from ipykernel.kernelapp import IPKernelApp

    app = IPKernelApp.instance()
    app.initialize(sys.argv[1:] if argv is None else argv)
    limit = int(cfg.get("output_chars", 1_000_000))
    sys.stdout = _CappedStream(sys.stdout, limit)
    sys.stderr = _CappedStream(sys.stderr, limit)
    app.start()


if __name__ == "__main__":
    main()
