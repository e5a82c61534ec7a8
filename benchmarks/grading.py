"""Benchmark: how many submissions a minute ``python -m coursekit grade --jobs 2`` grades.

Grades N copies (default 100) of one chapter's solution notebook (default: the first
solutions/*.ipynb that has graded tasks; else the toy chapter 99 of the grading tests) with the real
command line, checks that every copy got full marks, and prints submissions per minute and the
seconds per submission (wall clock), beside the target of 30 a minute.

Run: ``.venv/bin/python benchmarks/grading.py [--copies 100] [--jobs 2] [--notebook solutions/04_bind_pose.ipynb]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TOY = REPO / "tests" / "grading_fixtures"


def pick_notebook() -> tuple[Path, dict]:
    from coursekit.grading.grader import tasks_for_notebook
    from coursekit.grading.tasks import all_tasks

    tasks = all_tasks()
    for nb in sorted((REPO / "solutions").glob("*.ipynb")):
        if tasks_for_notebook(nb, None, tasks)[1]:
            return nb, {}
    env = {"PYTHONPATH": str(TOY) + os.pathsep + os.environ.get("PYTHONPATH", ""), "COURSEKIT_TASK_MODULES": "toy99"}
    return TOY / "solutions" / "99_toy.ipynb", env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--notebook", type=Path, default=None)
    args = parser.parse_args()
    if args.notebook:
        notebook, extra = args.notebook.resolve(), {}
    else:
        notebook, extra = pick_notebook()
    with tempfile.TemporaryDirectory(prefix="coursekit-bench-") as tmp:
        subs = Path(tmp) / "submissions"
        subs.mkdir()
        for i in range(args.copies):
            shutil.copy(notebook, subs / f"student{i:03d}_{notebook.name}")
        out = Path(tmp) / "grades.json"
        cmd = [sys.executable, "-m", "coursekit", "grade", *sorted(map(str, subs.iterdir())), "--json", str(out), "--jobs", str(args.jobs), "--quiet"]
        start = time.perf_counter()
        proc = subprocess.run(cmd, env={**os.environ, **extra}, capture_output=True, text=True)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            sys.exit(f"grading failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
        reports = json.loads(out.read_text())
    full = sum(r["total"] == r["max_total"] > 0 for r in reports)
    for r in reports:
        if r["total"] != r["max_total"] or "seconds" not in r:
            print(f"not full marks: {r['path']}: {r.get('notes')} {[(t['id'], t['status'], t['message']) for t in r['tasks'] if t['status'] != 'passed']}")
    per_minute = 60 * len(reports) / wall
    inner = sorted(r.get("seconds", 0.0) for r in reports)
    print(f"notebook: {notebook.relative_to(REPO) if notebook.is_relative_to(REPO) else notebook}")
    print(f"graded {len(reports)} copies with --jobs {args.jobs} in {wall:.1f} s ({full} with full marks)")
    print(f"  {per_minute:.1f} submissions per minute (target: at least 30)")
    print(f"  {wall / len(reports):.2f} s per submission overall; one submission takes {inner[len(inner) // 2]:.2f} s (median), {inner[-1]:.2f} s (slowest)")
    print(f"  machine load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if full != len(reports):
        sys.exit("some copies of the solution did not get full marks")


if __name__ == "__main__":
    main()
