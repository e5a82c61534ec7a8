"""Answer tasks: predict questions and graded self-checks, committed with ``ck.grading.answer``.

A student commits a value in an answer cell, ``ck.grading.answer("01.predict_pingpong", 2)``:

- in the student's kernel the value is judged at once against the task's cases (as ``check`` judges
  a function) and the task's explanation is printed after the attempt, never before;
- in the grader's sandbox (``COURSEKIT_GRADING`` set) nothing is judged: the FIRST value committed
  for that task while the notebook runs as Run All is recorded as a function of ``__main__``
  (:func:`answer_function`), which the sandbox calls like any task function. The value travels back as
  plain data on the existing wire; the grader judges it with the task's cases in its own process.

The kinds of value (:class:`Choice`, :class:`Number`, :class:`Vector`, :class:`Expression`) are the
task's ``answer`` spec; each gives the comparison of its cases. An :class:`Expression` is a short
formula in named quantities (``"1 - (r + 1) / R"``), evaluated by :func:`evaluate`: a whitelist of
arithmetic on the syntax tree, never ``eval``; its hidden cases bind the names to values drawn from
the grader's secret, so a number that answers the visible question alone scores 0.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Choice", "Number", "Vector", "Expression", "Bound", "evaluate", "answer", "answer_function", "case", "question"]

_PREFIX = "answer__"
_FUNCS = {"abs": abs, "min": min, "max": max, "floor": math.floor, "ceil": math.ceil, "sqrt": math.sqrt,
          "sin": math.sin, "cos": math.cos, "tan": math.tan, "atan2": math.atan2}
_CONSTS = {"pi": math.pi}
_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
        ast.Div: lambda a, b: a / b, ast.FloorDiv: lambda a, b: a // b, ast.Mod: lambda a, b: a % b}
MAX_EXPRESSION = 200  # characters


def answer_function(task_id: str) -> str:
    """The name under which the sandbox finds a task's committed answer, e.g. ``answer__01_predict_pingpong``."""
    return _PREFIX + task_id.replace(".", "_")


# --------------------------------------------------------------------------- safe expressions


def evaluate(text: str, names: dict[str, float]) -> float:
    r"""The value of the arithmetic expression ``text`` with ``names`` bound; never runs code.

    Allowed: numbers, the names in ``names`` and ``pi``, ``+ - * / // % **`` (exponent at most 64 in
    size), unary minus, parentheses, and ``abs min max floor ceil sqrt sin cos tan atan2``.

    Raises
    ------
    ValueError
        Anything else (an attribute, a subscript, a string, an unknown name, a call of anything
        else), naming what is not allowed; also a division by zero or a result that is not finite.
    """
    if not isinstance(text, str):
        raise ValueError(f"an expression must be a string such as \"1 - (r + 1) / R\", got {type(text).__name__}")
    if len(text) > MAX_EXPRESSION:
        raise ValueError(f"the expression is longer than {MAX_EXPRESSION} characters")
    allowed = f"numbers, {', '.join(sorted(names)) or 'no names'}, pi, + - * / // % ** and {', '.join(_FUNCS)}"
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        bars = " (write |x| as abs(x))" if "|" in text else ""
        raise ValueError(f"the expression {text!r} is not valid Python arithmetic ({exc.msg}){bars}; allowed: {allowed}") from None

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return node.value
        if isinstance(node, ast.Name):
            if node.id in names:
                return float(names[node.id])
            if node.id in _CONSTS:
                return _CONSTS[node.id]
            raise ValueError(f"unknown name {node.id!r}: use only {', '.join(sorted(names)) or 'numbers'}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            a, b = ev(node.left), ev(node.right)
            if isinstance(node.op, ast.Pow):
                if abs(b) > 64 or abs(a) > 1e12:
                    raise ValueError("a power too large for an answer")
                return a ** b
            op = _OPS.get(type(node.op))
            if op is None:
                raise ValueError(f"the operator {type(node.op).__name__} is not allowed")
            try:
                return op(a, b)
            except ZeroDivisionError:
                raise ValueError("the expression divides by zero") from None
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS
                and not node.keywords and len(node.args) <= 4):
            return _FUNCS[node.func.id](*[ev(a) for a in node.args])
        if isinstance(node, ast.Call):
            called = ast.unparse(node.func)
            raise ValueError(f"{called}(...) is not one of the functions an answer may call; allowed: {allowed}")
        raise ValueError(f"{type(node).__name__} is not allowed in an answer; allowed: {allowed}")

    try:
        value = float(ev(tree))
    except (TypeError, OverflowError) as exc:
        raise ValueError(f"the expression cannot be evaluated ({exc})") from None
    if not math.isfinite(value):
        raise ValueError("the expression's value is not finite")
    return value


# --------------------------------------------------------------------------- kinds of answer


@dataclass(frozen=True)
class Choice:
    """One of labelled options, ``{"a": "the image was flipped twice", ...}``; answered by its label."""

    options: dict[str, str]

    def compare(self, expected, actual) -> None:
        label = actual.strip().lower() if isinstance(actual, str) else actual
        if label not in self.options:
            raise AssertionError(f"{actual!r} is not one of the options {', '.join(repr(k) for k in self.options)}")
        if label != expected:
            raise AssertionError(f"{label!r} is not the right option")

    def describe(self) -> str:
        return "\n".join(f"  {k!r}: {v}" for k, v in self.options.items())


@dataclass(frozen=True)
class Number:
    """A number, right within ``atol``."""

    atol: float = 1e-6

    def compare(self, expected, actual) -> None:
        if isinstance(actual, bool) or not isinstance(actual, (int, float, np.integer, np.floating)):
            raise AssertionError(f"expected a number, got {type(actual).__name__} {actual!r:.60}")
        if not abs(float(actual) - float(expected)) <= self.atol:
            raise AssertionError(f"{float(actual):.6g} is not the right value")

    def describe(self) -> str:
        return "a number"


@dataclass(frozen=True)
class Vector:
    """A small array of numbers (a list of lists is fine) of a given shape, right within ``atol``."""

    shape: tuple[int, ...]
    atol: float = 1e-6

    def compare(self, expected, actual) -> None:
        try:
            a = np.asarray(actual, dtype=float)
        except (TypeError, ValueError):
            raise AssertionError(f"expected numbers of shape {self.shape}, got {actual!r:.80}") from None
        if a.shape != tuple(self.shape):
            raise AssertionError(f"expected shape {tuple(self.shape)}, got {a.shape}")
        wrong = np.argwhere(~(np.abs(a - np.asarray(expected, dtype=float)) <= self.atol))
        if len(wrong):
            raise AssertionError(f"{len(wrong)} of {a.size} numbers are not right (the first at index {tuple(int(i) for i in wrong[0])})")

    def describe(self) -> str:
        return f"numbers of shape {tuple(self.shape)}"


@dataclass(frozen=True)
class Bound:
    """The expected value of an :class:`Expression` case: the names' values and the right result."""

    names: dict[str, float]
    value: float


@dataclass(frozen=True)
class Expression:
    """A formula in ``names`` (a string), right when its value matches on every case's binding."""

    names: tuple[str, ...]
    atol: float = 1e-9

    def compare(self, expected: Bound, actual) -> None:
        if isinstance(actual, (int, float)) and not isinstance(actual, bool):
            raise AssertionError(f"expected a formula in {', '.join(self.names)} as a string, got the number {actual!r}: "
                                 "a number answers one question only")
        try:
            got = evaluate(actual, expected.names)
        except ValueError as exc:
            raise AssertionError(str(exc)) from None
        if not abs(got - expected.value) <= self.atol:
            at = ", ".join(f"{k} = {v:g}" for k, v in expected.names.items())
            raise AssertionError(f"with {at} your formula gives {got:.6g}, which is not right")

    def describe(self) -> str:
        return f"a formula in {', '.join(self.names)}, as a string"


# --------------------------------------------------------------------------- the student's calls


@dataclass
class _Attempts:
    first: dict[str, Any] = field(default_factory=dict)


_attempts = _Attempts()


def _same(a, b) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)))
    except Exception:  # noqa: BLE001
        return a is b


def answer(task_id: str, value) -> None:
    """Commit ``value`` as your answer to question ``task_id``; print the verdict and the explanation.

    ``...`` (the exercise's placeholder) is not an answer: nothing is committed. In the grader, the
    first value committed for a task while the notebook runs top to bottom is the one graded.

    Examples
    --------
    >>> ck.grading.answer("01.predict_pingpong", 2)  # doctest: +SKIP
    """
    import sys

    from .. import config

    if config.get("COURSEKIT_GRADING"):
        if value is not ...:
            ns = sys.modules["__main__"].__dict__

            def committed(*args, **kwargs):
                return value

            committed.__module__ = "__main__"
            ns.setdefault(answer_function(str(task_id)), committed)
        return
    from .check import show_text

    try:
        text = answer_report(task_id, value)
    except BaseException as exc:  # noqa: BLE001 - an answer cell never raises
        text = f"Answer {task_id}: the check itself failed ({type(exc).__name__}: {exc}); please report this"
    show_text(text)


def answer_report(task_id: str, value) -> str:
    """The text :func:`answer` prints: the verdict, then (after an attempt only) the explanation."""
    from .check import check_report
    from .tasks import get_task

    try:
        task = get_task(task_id)
    except Exception as exc:  # noqa: BLE001
        return f"Answer {task_id}: {exc}"
    if task.kind != "answer":
        return f"Answer {task_id}: this task asks for a function; check it with ck.grading.check({task_id!r}, {task.function})"
    if value is ...:
        lines = [f"Answer {task_id}: not answered yet. Replace ... with your answer ({task.answer.describe().strip()})."]
        if isinstance(task.answer, Choice):
            lines = [lines[0].split(" (")[0] + ", one of:", task.answer.describe()]
        return "\n".join(lines)
    first = _attempts.first.setdefault(task_id, value)

    def committed(*args, **kwargs):
        return value

    report = check_report(task_id, committed)
    # "fix the cases above" would invite trying options until one is right: a prediction is worth
    # what it is before the explanation, and the grader only sees the answer the notebook commits
    report.closing = ("The grader scores the answer your notebook commits." if report.passed else
                      "The grader scores the answer your notebook commits. Read the explanation first, and change "
                      "your answer only once you see why this one is wrong.")
    lines = [report.text()]
    if not _same(first, value):
        lines.append(f"  (your first answer in this session was {first!r})")
    if task.explanation:
        lines.append("Explanation: " + task.explanation)
    return "\n".join(lines)


def case(task_id: str, number: int):
    """``(args, kwargs)`` of visible case ``number`` (1-based, as a check report numbers them) of a task.

    A failed case in a check report names this call, so that its inputs can be rebuilt in the
    notebook: ``args, kwargs = ck.grading.case("01.keyframe_at", 3); keyframe_at(*args, **kwargs)``.
    """
    from ..errors import GradingError
    from .tasks import get_task

    cases = get_task(task_id).visible_cases()
    if not isinstance(number, int) or not 1 <= number <= len(cases):
        raise GradingError(f"{task_id} has visible cases 1 to {len(cases)}, not {number!r}")
    import copy

    c = cases[number - 1]
    return copy.deepcopy(tuple(c.args)), copy.deepcopy(dict(c.kwargs))


def question(id: str, title: str, answer, right, explanation: str, *, points: float = 0.5, difficulty: int = 1,
             minutes: int = 3, label: str = "your answer"):
    """An answer task with one fixed question: ``right`` is its answer (compute it with coursekit, don't type it).

    For a question whose answer depends on quantities, use an :class:`Expression` with visible and
    hidden :class:`Bound` cases instead (see ``01.predict_oy``), so that hidden cases apply.
    """
    from .task import Case, Task

    return Task(id=id, function="", kind="answer", title=title, answer=answer, explanation=explanation, points=points,
                difficulty=difficulty, minutes=minutes, visible=lambda rng: [Case((), {}, right, label)])
