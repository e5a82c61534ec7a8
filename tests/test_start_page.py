"""notebooks/00_start.ipynb: its chapter map matches the course, its quoted check output is real, the grader
ignores it, and coursekit.doctor.summary folds the doctor's checks into its short table."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import numpy as np

import coursekit as ck
from coursekit import doctor
from coursekit.grading import all_tasks
from coursekit.grading.chapters import tasks_for_notebook

REPO = Path(__file__).resolve().parents[1]
START = REPO / "notebooks" / "00_start.ipynb"


def _markdown() -> str:
    return "\n".join(c.source for c in nbformat.read(START, 4).cells if c.cell_type == "markdown")


def test_the_chapter_map_lists_every_chapter_with_a_realistic_time():
    rows = re.findall(r"^\| (\d{2}[a-z]?) \| \[[^]]+\]\(([^)]+)\) \|[^|]+\| \[exercises\]\(([^)]+)\) \| "
                      r"(\d+) \+ (\d+) = \*\*(\d+) min\*\* \|$", _markdown(), flags=re.M)
    lessons = sorted(p.name for p in (REPO / "notebooks").glob("*.ipynb") if p.name != START.name)
    assert [r[1] for r in rows] == lessons
    for nn, lesson, exercise, a, b, total in rows:
        assert lesson.startswith(nn + "_") and (REPO / "exercises" / Path(exercise).name).is_file(), nn
        assert int(a) + int(b) == int(total) and 45 <= int(total) <= 150, nn
        # the exercise time is the tasks' own estimates, as each task's heading shows them
        assert int(b) == sum(t.minutes for tid, t in all_tasks().items() if tid.split(".")[0] == nn), nn


def test_the_quoted_check_output_is_what_check_prints():
    quoted = re.search(r"```\n(.*?)\n\s*```", _markdown(), flags=re.S).group(1)
    quoted = "\n".join(line[3:] if line.startswith("   ") else line for line in quoted.splitlines())
    text = ck.grading.check_report("04.skinning_matrices", lambda K_a, K_b: np.asarray(K_b) @ np.linalg.inv(np.asarray(K_a))).text()
    assert quoted.strip() == text.strip()


def test_the_grader_finds_no_chapter_in_the_start_page():
    nb = nbformat.read(START, 4)
    assert tasks_for_notebook(START, nb, all_tasks()) == (None, [])


def test_the_doctor_cell_is_ignored_by_nbval_and_calls_the_doctor():
    [cell] = [c for c in nbformat.read(START, 4).cells if "doctor.summary" in c.source]
    assert "nbval-ignore-output" in cell.metadata.get("tags", [])
    assert "execution" not in cell.metadata


def test_summary_folds_what_is_fine_and_keeps_every_problem():
    checks = [doctor.Check("coursekit", "ok", "0.1"), doctor.Check("python", "ok", "3.11"),
              doctor.Check("numpy", "ok", "2.0"), doctor.Check("scipy", "fail", "not installed (make setup)"),
              doctor.Check("vtk", "warn", "not installed: 3D views fall back to matplotlib"),
              doctor.Check("3D rendering", "ok", "VTK 9 renders off screen with EGL (llvmpipe; probe 2.1 s)"),
              doctor.Check("data: gltf/Fox", "ok", "present"), doctor.Check("data: gltf/CesiumMan", "warn", "missing"),
              doctor.Check("chromium", "ok", "/usr/bin/chromium")]
    rows = doctor.summary(checks)
    assert [(r.name, r.status) for r in rows] == [
        ("coursekit", "ok"), ("python", "ok"), ("packages", "ok"), ("scipy", "fail"), ("vtk", "warn"),
        ("3D rendering", "ok"), ("chromium", "ok"), ("real course data", "warn")]
    assert rows[2].detail == "1 of 3 installed: numpy 2.0"
    assert rows[5].detail == "VTK 9 renders off screen with EGL (llvmpipe)"  # no timing: stored pages repeat
    assert rows[-1].detail.startswith("1 of 2 assets here; missing: gltf/CesiumMan;")
    corrupt = checks + [doctor.Check("data: md5/guard", "warn", "present but not verified: sha256 differs")]
    assert [r.name for r in doctor.summary(corrupt)][-2:] == ["data: md5/guard", "real course data"]
    all_fine = [c for c in checks if c.status == "ok"]
    assert [r.name for r in doctor.summary(all_fine)][-1] == "real course data"
    assert doctor.summary(all_fine)[-1].status == "ok"
