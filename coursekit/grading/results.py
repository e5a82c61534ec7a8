"""Typed results, shared by :func:`coursekit.grading.check` and the grader.

One :class:`Status` for a case, a task and a check; :class:`CaseResult` and :class:`TaskResult` for
what a check cell or the grader found about a task, :class:`SubmissionResult` for a graded notebook.
``to_dict()`` gives the JSON report's objects (whose keys are unchanged: ``id, points, max_points,
status, message``; ``path, sha256, chapter, tasks, total, max_total, notes, seconds``; plus the newer
ones listed below). :meth:`TaskResult.text` is what a check cell prints.
"""

from __future__ import annotations

import enum
import textwrap
from dataclasses import asdict, dataclass, field

__all__ = ["Status", "CaseResult", "TaskResult", "SubmissionResult"]


class Status(str, enum.Enum):
    """What happened; a ``str`` so that ``status == "passed"`` and JSON keep working."""

    PASSED = "passed"
    FAILED = "failed"  # a wrong answer
    ERROR = "error"  # an exception, a crash, sys.exit, a missing function
    TIMEOUT = "timeout"
    NOT_ATTEMPTED = "not_attempted"  # the stub still raises NotImplementedError
    FORBIDDEN = "forbidden"  # uses coursekit's reference for this task
    INTERRUPTED = "interrupted"  # check() only: the user pressed interrupt
    SKIPPED = "skipped"  # check() only: the remaining cases were not run
    UNKNOWN_TASK = "unknown_task"  # check() only

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    __hash__ = str.__hash__  # {"passed": ...}[Status.PASSED] works


@dataclass
class CaseResult:
    """One case: its label, whether it was hidden, its status and the message of a failure.

    ``hint`` and ``inputs`` (the arguments, summarized and named after the student's parameters) are
    shown by a check cell for a visible case that failed; the grader leaves them empty.
    """

    label: str
    hidden: bool
    status: Status
    message: str = ""
    group: str = ""
    hint: str = ""
    inputs: str = ""
    rebuild: str = ""  # check() only: a call that rebuilds the case's inputs in the notebook

    @property
    def passed(self) -> bool:
        return self.status == Status.PASSED

    def to_dict(self) -> dict:
        d = asdict(self)
        d["status"] = str(self.status)
        for key in ("hint", "inputs", "rebuild"):  # check() only: the grader's JSON keeps its keys
            if not d[key]:
                del d[key]
        return d


_DETAILS = 3  # failing cases a check report shows in full; the rest by label only, to keep it short


def _points(p: float) -> str:
    p = float(p)
    return f"{int(p)} point{'s' if p != 1 else ''}" if p.is_integer() else f"{p:g} points"


@dataclass
class TaskResult:
    """One task: of one submission (the grader), or of a check cell (:func:`coursekit.grading.check`).

    A check cell's result has ``checked=True``: its cases are the visible ones only, ``more_hidden``
    counts the hidden cases that only the grader runs, and it awards no points (``points`` stays 0).
    """

    id: str
    max_points: float
    status: Status = Status.ERROR
    points: float = 0.0
    message: str = ""
    cases: list[CaseResult] = field(default_factory=list)
    groups: list[dict] = field(default_factory=list)  # [{"name", "points", "max_points", "passed", "cases"}]
    title: str = ""
    checked: bool = False
    more_hidden: int = 0
    meta: str = ""  # "difficulty 2 of 3, about 15 minutes" (check() only)
    notes: list[str] = field(default_factory=list)  # advice that is not a failure (check() only)
    closing: str = ""  # check() only: the report's last line instead of the default (an answer's)

    @property
    def passed(self) -> bool:
        return self.status == Status.PASSED

    def text(self) -> str:
        """The report a check cell prints: a verdict, each case, the first failures in full, a hint."""
        head = f"Check {self.id}"
        if self.title:
            head += f" ({self.title})"
        if self.meta and self.checked:
            head += f" [{self.meta}]"
        if self.status == Status.UNKNOWN_TASK:
            return f"{head}: {self.message}"
        if self.status == Status.NOT_ATTEMPTED:
            return "\n".join([
                f"{head}: not attempted yet.",
                "  The function still raises NotImplementedError: replace the `raise NotImplementedError`",
                "  line with your code, run its cell, then run this cell again.",
            ])
        if self.message and not self.cases:
            return f"{head}: {self.message}"
        n_pass = sum(c.passed for c in self.cases)
        if len(self.cases) == 1:  # an answer to one question: right or not
            lines = [f"{head}: {'right' if n_pass else 'not right'} (worth {_points(self.max_points)})."]
        else:
            verdict = "all" if n_pass == len(self.cases) else f"{n_pass} of"
            lines = [f"{head}: {verdict} {len(self.cases)} {'visible ' if self.checked else ''}cases passed "
                     f"(the task is worth {_points(self.max_points)} when every case passes)."]
        shown = 0
        hints: list[str] = []
        said: list[str] = []  # long errors (a shader's log) are shown once, not once per case
        for c in self.cases:
            mark = {"passed": "  [pass]", "failed": "  [FAIL]", "error": "  [ERROR]"}.get(c.status, f"  [{c.status}]")
            lines.append(f"{mark} {c.label}" + (" (hidden)" if c.hidden else ""))
            if c.passed:
                continue
            shown += 1
            if c.hint and c.hint not in hints:
                hints.append(c.hint)
            if shown > _DETAILS:
                continue
            if c.inputs:
                lines.append(f"         input: {c.inputs}")
            if c.rebuild:
                lines.append(f"         rebuild it: {c.rebuild}")
            if c.message and c.message in said:
                lines.append("         the same error as above")
                continue
            said.append(c.message)
            first, *rest = c.message.splitlines() or [""]
            lines.append("         " + first.strip())
            # dedented, not stripped: a shader excerpt's ">" marks and line numbers stay in their columns
            lines += ["           " + part.rstrip() for part in textwrap.dedent("\n".join(rest)).splitlines()]
        if shown > _DETAILS:
            lines.append(f"  (details shown for the first {_DETAILS} failing cases only)")
        # once per check, not once per failed case: the same advice repeated reads as noise
        lines += [f"  hint: {h}" for h in hints]
        lines += [f"  note: {n}" for n in self.notes]
        if self.checked and self.closing:
            lines.append(self.closing)
        elif self.checked:
            more = f"The grader runs these and {self.more_hidden} more hidden cases" if self.more_hidden else "The grader runs these cases again"
            if self.passed:
                lines.append(f"{more}; passing here is a good sign, not yet a guarantee.")
            else:
                lines.append(f"{more}. Fix the cases above first.")
        elif self.message:
            lines.append(f"  {self.message}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "points": float(self.points),
            "max_points": float(self.max_points),
            "status": str(self.status),
            "message": self.message,
            "groups": list(self.groups),
            "cases": [c.to_dict() for c in self.cases],
        }


@dataclass
class SubmissionResult:
    """One submission: the JSON report's object."""

    path: str
    sha256: str = ""
    chapter: str | None = None
    tasks: list[TaskResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    grader_error: str = ""  # non-empty: the sandbox failed for a reason that is not the student's
    chapter_mismatch: str = ""  # non-empty: the notebook looks like another chapter than it was graded as
    student: str = ""
    assignment: str = ""
    submitted: str = ""  # ISO time of the file (or of the manifest's entry)
    late: bool = False
    max_total: float = 0.0
    cpu_seconds: float = 0.0  # CPU time the sandbox reported using (its own claim: for benchmarks only)

    @property
    def total(self) -> float:
        return float(sum(t.points for t in self.tasks))

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "sha256": self.sha256,
            "student": self.student,
            "assignment": self.assignment,
            "chapter": self.chapter,
            "tasks": [t.to_dict() for t in self.tasks],
            "total": self.total,
            "max_total": float(self.max_total),
            "notes": list(dict.fromkeys(self.notes)),
            "grader_error": self.grader_error,
            "chapter_mismatch": self.chapter_mismatch,
            "submitted": self.submitted,
            "late": self.late,
            "seconds": round(self.seconds, 2),
            "cpu_seconds": round(self.cpu_seconds, 2),
        }
