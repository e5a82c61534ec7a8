"""``check(task_id, func)``: the instant feedback of an exercise's check cell.

Runs the task's visible cases on the student's function in the student's own kernel and prints a
short report. It never raises: a wrong id, a stub, an exception or a strange return value all become
lines of the report. The grader runs the same cases plus hidden ones, elsewhere. The report is a
:class:`~coursekit.grading.results.TaskResult` (``checked=True``), the type the grader reports a task
with; :func:`check_report` returns it, :func:`check` prints its ``text()``.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from .compare import Raises, summarize
from .outcome import call_function, judge
from .results import CaseResult, Status, TaskResult

__all__ = ["check", "check_report"]


def _inputs(case, func=None) -> str:
    # name each argument after the student's own parameter (K=..., B=...): which array went where is
    # often the whole point of a task
    try:
        params = [p.name for p in inspect.signature(func).parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        params = []
    parts = [f"{params[i]}={summarize(a, 70)}" if i < len(params) else summarize(a, 70) for i, a in enumerate(case.args)]
    parts += [f"{k}={summarize(v, 70)}" for k, v in case.kwargs.items()]
    text = ", ".join(parts)
    return text if len(text) <= 240 else text[:237] + "..."


def _equal(a: Any, b: Any, depth: int = 0) -> bool:
    """Whether ``a`` still equals its copy ``b``: arrays by value (NaN equal to NaN), containers and
    plain objects (a Pose's channels) item by item."""
    if depth > 20:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        try:
            return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=np.asarray(a).dtype.kind in "fc"))
        except (TypeError, ValueError):
            return bool(np.array_equal(a, b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y, depth + 1) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k], depth + 1) for k in a)
    slots = [n for cls in type(a).__mro__ for n in getattr(cls, "__slots__", ())]
    if slots:
        return all(_equal(getattr(a, n, None), getattr(b, n, None), depth + 1) for n in slots)
    if hasattr(a, "__dict__") and not isinstance(a, type) and not callable(a):
        return _equal(vars(a), vars(b), depth + 1)
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - an object whose == raises: not ours to judge
        return True


def _changed_arguments(func: Callable, case, args: tuple, kwargs: dict) -> list[str]:
    """The names of the arguments that a call changed in place (compared with the case's own inputs)."""
    try:
        params = [p.name for p in inspect.signature(func).parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        params = []
    changed = [params[i] if i < len(params) else f"argument {i + 1}"
               for i, (after, before) in enumerate(zip(args, case.args)) if not _equal(after, before)]
    return changed + [k for k in kwargs if not _equal(kwargs[k], case.kwargs.get(k))]


def check_report(task_id: str, func: Callable) -> TaskResult:
    """Run the visible cases of ``task_id`` on ``func``; the report (never raises).

    Returns
    -------
    TaskResult
        ``checked=True``; ``status`` passed, failed, error, not_attempted or unknown_task; one
        :class:`~coursekit.grading.results.CaseResult` per case run (with the hint and the inputs of
        a failure); ``more_hidden`` hidden cases left to the grader; ``text()`` is what :func:`check`
        prints.
    """
    from .tasks import get_task

    try:
        task = get_task(task_id)
    except Exception as exc:  # noqa: BLE001 - an unknown id or a broken task module
        return TaskResult(task_id, 0.0, Status.UNKNOWN_TASK, message=str(exc), checked=True)
    report = TaskResult(task_id, float(task.points), Status.PASSED, title=task.title, checked=True, meta=task.meta())
    if not callable(func):
        report.status = Status.ERROR
        report.message = (
            f"expected the function {task.function!r}, got {type(func).__name__} {summarize(func, 60)}; "
            f"pass the function itself: check({task_id!r}, {task.function})"
        )
        return report
    try:
        cases = task.visible_cases()
        report.more_hidden = len(task.hidden_cases())
    except Exception as exc:  # noqa: BLE001 - a bug in a task module must not look like the student's
        report.status = Status.ERROR
        report.message = f"the task's cases could not be built ({type(exc).__name__}: {exc}); please report this to the course maintainers"
        return report
    from .outcome import Outcome
    from .traps import active, hits, install_traps

    try:
        install_traps(list(task.references))  # an early warning; the grader strips the references instead
    except Exception:  # noqa: BLE001
        pass
    not_implemented = 0

    def add(label, status, message="", hint="", inputs="", group="", number=0):
        rebuild = ""
        if inputs and number and task.kind != "answer":
            # the one line that gives the student the case's inputs, however large, in their notebook
            rebuild = f"args, kwargs = ck.grading.case({task_id!r}, {number}); {task.function}(*args, **kwargs)"
        report.cases.append(CaseResult(label, False, status, message, group, hint or "", inputs if task.kind != "answer" else "", rebuild))

    for number, case in enumerate(cases, start=1):
        label = case.label or f"case {len(report.cases) + 1}"
        hint = case.hint or task.hint
        # the function gets copies, so that one case cannot change another's inputs, and so that a function
        # which overwrites its inputs is caught: the grader does not mind, but the student's own notebook will
        args, kwargs = copy.deepcopy(tuple(case.args)), copy.deepcopy(dict(case.kwargs))
        with active(task.references):
            outcome = call_function(func, args, kwargs)
        if outcome.kind == "value" and not report.notes:
            changed = _changed_arguments(func, case, args, kwargs)
            if changed:
                names = ", ".join(f"`{n}`" for n in changed)
                report.notes.append(
                    f"your function changed its input {names} in place (case {number}: {label}). The check and the "
                    "grader pass a copy, so the result can still be right, but in your notebook the caller's array "
                    "is overwritten and later cells see the changed values: work on a copy (np.array(x, dtype=float) "
                    "copies; np.asarray does not)")
        if hits() and outcome.kind != "forbidden":
            outcome = Outcome("forbidden", message=sorted(hits())[0])
        if outcome.kind == "not_implemented" and not (isinstance(case.expected, Raises) and case.expected.name == "NotImplementedError"):
            not_implemented += 1
            add(label, Status.NOT_ATTEMPTED, "raises NotImplementedError", hint, _inputs(case, func), case.group, number)
            continue
        if outcome.kind == "interrupted":
            add(label, Status.INTERRUPTED, "interrupted by the user; the remaining cases were not run", group=case.group)
            break
        if outcome.kind == "forbidden":
            add(label, Status.ERROR, f"calls {outcome.message}, coursekit's own solution; the grader gives 0 points for that", "",
                _inputs(case, func), case.group, number)
            continue
        problem = judge(case, outcome, task)
        if problem is None:
            add(label, Status.PASSED, group=case.group)
            continue
        status = Status.ERROR if outcome.kind == "error" and not isinstance(case.expected, Raises) else Status.FAILED
        add(label, status, problem, hint, _inputs(case, func), case.group, number)
        if status == Status.ERROR and {"MemoryError", "RecursionError"} & set(outcome.exc_types):
            # a memory or recursion bomb: running it on every case only makes the student wait
            add("(the remaining cases were skipped)", Status.SKIPPED)
            break
    if cases and not_implemented == len(cases):
        report.status = Status.NOT_ATTEMPTED
    elif all(c.passed for c in report.cases):
        report.status = Status.PASSED
    elif any(c.status == Status.ERROR for c in report.cases):
        report.status = Status.ERROR
    else:
        report.status = Status.FAILED
    return report


def check(task_id: str, func: Callable) -> None:
    """Run the visible cases of exercise task ``task_id`` on your function ``func`` and print a report.

    Each case is listed as passed or failed; a failure shows the input, the expected and the actual
    value (arrays summarized, the largest difference and where) and a hint. A function that still
    raises ``NotImplementedError`` reads "not attempted". Never raises.

    Parameters
    ----------
    task_id : str
        For example ``"04.bind_pose_matrices"``.
    func : callable
        Your function (the function object, not a call of it).

    Examples
    --------
    >>> ck.grading.check("03.combine", combine)  # doctest: +SKIP
    """
    from .. import config

    if config.get("COURSEKIT_GRADING"):
        # inside the grader's sandbox: the grader runs every case itself, and the references that
        # the visible cases are computed with are not there
        print(f"Check {task_id}: skipped while grading")
        return
    try:
        text = check_report(task_id, func).text()
    except BaseException as exc:  # noqa: BLE001 - the promise is: never raise in a check cell
        text = f"Check {task_id}: the check itself failed ({type(exc).__name__}: {exc}); please report this"
    show_text(text)


#: Line starts that get a colour in the notebook: what a student scans the report for.
_MARKS = {"[pass]": "#1a7f37", "[FAIL]": "#b00020", "[ERROR]": "#b00020"}


class CheckText:
    """A check's report as a notebook shows it: the plain text, and HTML that wraps between words.

    JupyterLab shows printed text with ``word-break: break-all``, so in a narrow cell a long line
    breaks inside words ("expec / ted"). The HTML keeps each line's indent, wraps its continuation
    under its own text (a hanging indent) and breaks a word only when it is longer than the line.
    """

    def __init__(self, text: str):
        self.text = str(text)

    def __repr__(self) -> str:
        return self.text

    __str__ = __repr__

    def _repr_html_(self) -> str:
        import html

        rows = []
        for line in self.text.splitlines():
            body = line.lstrip(" ")
            indent = len(line) - len(body)
            colour = next((c for mark, c in _MARKS.items() if body.startswith(mark)), None)
            escaped = html.escape(body)
            if colour is not None:
                mark = next(m for m in _MARKS if body.startswith(m))
                escaped = f"<b style='color:{colour}'>{html.escape(mark)}</b>{html.escape(body[len(mark):])}"
            rows.append(f"<div style='margin-left:{indent}ch;padding-left:2ch;text-indent:-2ch'>{escaped or '&nbsp;'}</div>")
        return ("<div class='ck-check' style='font-family:var(--jp-code-font-family,monospace);"
                "font-size:var(--jp-code-font-size,13px);line-height:1.35;white-space:pre-wrap;"
                "word-break:normal;overflow-wrap:anywhere'>" + "".join(rows) + "</div>")


def show_text(text: str) -> None:
    """Print ``text``, or in a notebook display it as :class:`CheckText` (wrapped between words)."""
    import sys

    shell = sys.modules.get("IPython")
    ip = shell.get_ipython() if shell is not None else None
    if getattr(ip, "kernel", None) is not None:  # a notebook's kernel; a terminal IPython prints
        from IPython.display import display

        display(CheckText(text))
    else:
        print(text)
