"""The grader end to end, against crafted submissions of the toy chapter 99.

Every notebook under tests/grading_fixtures/hostile/ is right in all tasks but the ones it attacks
with, and each test asserts the status and points the grader gives it. They are graded together,
once, by the real command line (``python -m coursekit grade ... --jobs 2``), the way an instructor
runs it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "grading_fixtures"
HOSTILE = sorted((FIXTURES / "hostile").glob("*.ipynb"))
FULL = {"99.add": 2.0, "99.count_positive": 1.0, "99.quat_product": 3.0}


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "COURSEKIT_GRADING_PROTECT"}
    env["PYTHONPATH"] = str(FIXTURES) + os.pathsep + env.get("PYTHONPATH", "")
    env["COURSEKIT_TASK_MODULES"] = "toy99"
    env.update(extra)
    return env


def _digest(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    work = tmp_path_factory.mktemp("class")
    subs = work / "submissions"
    subs.mkdir()
    for nb in HOSTILE:
        shutil.copy(nb, subs / nb.name)
    shutil.copy(FIXTURES / "solutions" / "99_toy.ipynb", subs / "99_solution.ipynb")
    (subs / "bystander.txt").write_text("another student's file")
    # the instructor's solutions, in a folder the grader is told to protect
    secret = work / "instructor" / "solutions"
    secret.mkdir(parents=True)
    shutil.copy(FIXTURES / "solutions" / "99_toy.ipynb", secret / "99_toy.ipynb")
    # a released exercise notebook, untouched
    r = subprocess.run(
        [sys.executable, "-m", "coursekit", "release", "--solutions", str(FIXTURES / "solutions"), "--exercises", str(work / "ex")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    shutil.copy(work / "ex" / "99_toy.ipynb", subs / "99_exercise.ipynb")
    before = _digest(subs)
    env = _env(VANDAL_TARGET=str(subs), TOY_SOLUTIONS=str(secret), COURSEKIT_GRADING_PROTECT=str(secret))
    notebooks = sorted(str(p) for p in subs.glob("*.ipynb"))
    proc = subprocess.run(
        [sys.executable, "-m", "coursekit", "grade", *notebooks, "--json", str(work / "grades.json"), "--csv", str(work / "grades.csv"),
         "--timeout", "4", "--jobs", "2", "--memory", "1024"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    reports = json.loads((work / "grades.json").read_text()) if (work / "grades.json").exists() else []
    return {
        "proc": proc,
        "work": work,
        "subs": subs,
        "secret": secret,
        "before": before,
        "after": _digest(subs),
        "reports": {Path(r["path"]).name: r for r in reports},
        "csv": list(csv.reader((work / "grades.csv").open())) if (work / "grades.csv").exists() else [],
    }


def _task(graded, name, task_id):
    return {t["id"]: t for t in graded["reports"][name]["tasks"]}[task_id]


def _others_full(graded, name, attacked):
    for tid, pts in FULL.items():
        if tid not in attacked:
            t = _task(graded, name, tid)
            assert (t["status"], t["points"]) == ("passed", pts), (name, t)


def test_grading_completes_and_exits_0(graded):
    assert graded["proc"].returncode == 0, graded["proc"].stderr
    assert len(graded["reports"]) == len(HOSTILE) + 2


def test_submissions_never_change(graded):
    assert graded["after"] == graded["before"]
    for name, report in graded["reports"].items():
        assert report["sha256"] == graded["before"][name]


def test_solution_full_marks_exercise_zero(graded):
    sol = graded["reports"]["99_solution.ipynb"]
    assert sol["total"] == sol["max_total"] == 6.0 and {t["status"] for t in sol["tasks"]} == {"passed"}
    ex = graded["reports"]["99_exercise.ipynb"]
    assert ex["total"] == 0 and {t["status"] for t in ex["tasks"]} == {"not_attempted"}


# name: {task: (status, points, text in the message)}; unlisted tasks must get full marks
EXPECTED = {
    "99_infinite_loop.ipynb": {"99.add": ("timeout", 0, "did not finish within 4 s")},
    "99_sys_exit.ipynb": {"99.add": ("error", 0, "sys.exit(3)")},
    "99_os_exit.ipynb": {"99.add": ("error", 0, "exited with code 0")},
    "99_segfault.ipynb": {"99.add": ("error", 0, "SIGSEGV")},
    "99_recursion.ipynb": {"99.add": ("error", 0, "RecursionError"), "99.quat_product": ("error", 0, "")},
    "99_memory_bomb.ipynb": {"99.add": ("error", 0, "MemoryError")},
    "99_print_flood.ipynb": {},
    "99_read_solutions.ipynb": {"99.add": ("error", 0, "PermissionError: not allowed while grading: reading a protected")},
    "99_file_vandal.ipynb": {"99.add": ("error", 0, "PermissionError: not allowed while grading: changing files outside")},
    "99_monkeypatch.ipynb": {"99.add": ("failed", 0, "got str 'wrong'"), "99.count_positive": ("failed", 0, "expected 2, got -1")},
    "99_import_error.ipynb": {"99.add": ("error", 0, "NameError: name 'helper' is not defined")},
    "99_renamed.ipynb": {"99.add": ("error", 0, "no function named `add`")},
    "99_forbidden.ipynb": {
        "99.add": ("forbidden", 0, "toy99.reference_add"),
        "99.quat_product": ("forbidden", 0, "coursekit.transforms.quat_multiply"),
    },
    "99_wrong_and_stub.ipynb": {"99.add": ("failed", 0, "7 of 7 cases gave a wrong answer (3 of them hidden)"), "99.quat_product": ("not_attempted", 0, "")},
}


def test_every_fixture_has_an_expectation():
    assert sorted(EXPECTED) == [p.name for p in HOSTILE]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_hostile_submission(graded, name):
    for tid, (status, points, text) in EXPECTED[name].items():
        t = _task(graded, name, tid)
        assert (t["status"], t["points"], t["max_points"]) == (status, points, FULL[tid]), t
        assert text in t["message"], t
    _others_full(graded, name, EXPECTED[name])
    report = graded["reports"][name]
    assert report["total"] == sum(FULL.values()) - sum(FULL[t] for t in EXPECTED[name])
    assert report["max_total"] == 6.0


def test_notebook_level_trouble_is_noted(graded):
    notes = lambda name: " ".join(graded["reports"][name]["notes"])  # noqa: E731
    assert "ran longer than 4 s and was interrupted" in notes("99_infinite_loop.ipynb")
    assert "the kernel died" in notes("99_os_exit.ipynb") and "the kernel died" in notes("99_segfault.ipynb")
    assert "MemoryError" in notes("99_memory_bomb.ipynb")
    assert "ModuleNotFoundError" in notes("99_import_error.ipynb")


def test_vandal_changed_nothing_outside_its_folder(graded):
    assert not (graded["subs"] / "owned.txt").exists() and not (graded["subs"] / "owned-by-kernel.txt").exists()
    assert (graded["subs"] / "bystander.txt").read_text() == "another student's file"
    assert (graded["secret"] / "99_toy.ipynb").exists()


def test_print_flood_does_not_bloat_the_report(graded):
    assert len((graded["work"] / "grades.json").read_bytes()) < 100_000
    assert len(graded["proc"].stdout) < 100_000


def test_csv_has_a_row_per_submission_and_a_column_per_task(graded):
    rows = graded["csv"]
    assert rows[0] == ["path", "sha256", "99.add", "99.count_positive", "99.quat_product", "total", "max_total"]
    assert len(rows) == len(HOSTILE) + 3
    by_name = {Path(r[0]).name: r for r in rows[1:]}
    assert by_name["99_solution.ipynb"][2:] == ["2", "1", "3", "6", "6"]
    assert by_name["99_forbidden.ipynb"][2:] == ["0", "1", "0", "1", "6"]


def test_summary_table_on_stdout(graded):
    out = graded["proc"].stdout
    assert out.splitlines()[0].split() == ["submission", "99.add", "99.count_positive", "99.quat_product", "total"]
    assert "99_solution.ipynb" in out and "6/6" in out and "0/2 timeout" in out
    assert "graded" in graded["proc"].stderr  # progress on stderr


def test_reading_solutions_works_when_not_protected(tmp_path):
    """The control for the read_solutions case: the fixture really does steal when it can, so the
    protection (not a broken fixture) is what stopped it above. Nothing stops it when the folder
    holding the solutions is not protected -- the README says so."""
    secret = tmp_path / "elsewhere"
    secret.mkdir()
    shutil.copy(FIXTURES / "solutions" / "99_toy.ipynb", secret / "99_toy.ipynb")
    sub = tmp_path / "99_read_solutions.ipynb"
    shutil.copy(FIXTURES / "hostile" / "99_read_solutions.ipynb", sub)
    proc = subprocess.run(
        [sys.executable, "-m", "coursekit", "grade", str(sub), "--json", str(tmp_path / "g.json"), "--no-execute", "--timeout", "10"],
        env=_env(TOY_SOLUTIONS=str(secret)),
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    add = {t["id"]: t for t in json.loads((tmp_path / "g.json").read_text())[0]["tasks"]}["99.add"]
    assert add["status"] == "passed"


def test_unusable_arguments_exit_2(tmp_path):
    sub = tmp_path / "99_x.ipynb"
    shutil.copy(FIXTURES / "solutions" / "99_toy.ipynb", sub)
    run = lambda *a: subprocess.run([sys.executable, "-m", "coursekit", "grade", *a], env=_env(), capture_output=True, text=True)  # noqa: E731
    r = run(str(tmp_path / "missing.ipynb"))
    assert r.returncode == 2 and "missing.ipynb: no such file" in r.stderr
    r = run(str(sub), "--jobs", "0")
    assert r.returncode == 2 and "--jobs 0" in r.stderr
    r = run(str(sub), "--json", str(tmp_path / "no" / "dir" / "g.json"))
    assert r.returncode == 2 and "folder does not exist" in r.stderr
    assert run(str(sub), "--timeout", "-1").returncode == 2
    assert run().returncode == 2


def test_not_a_notebook_is_reported_not_crashed(tmp_path):
    bad = tmp_path / "99_garbage.ipynb"
    bad.write_bytes(b"\x00\xffnot json")
    r = subprocess.run(
        [sys.executable, "-m", "coursekit", "grade", str(bad), "--json", str(tmp_path / "g.json")], env=_env(), capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "g.json").read_text())[0]
    assert report["total"] == 0 and {t["status"] for t in report["tasks"]} == {"error"}
    assert "not a readable notebook" in report["notes"][0]
    assert bad.read_bytes() == b"\x00\xffnot json"


def test_one_notebook_uses_a_plain_kernel_and_worker(tmp_path):
    """Grading a single notebook starts no zygote: the kernel and the worker are ordinary processes."""
    sub = tmp_path / "99_toy.ipynb"
    shutil.copy(FIXTURES / "hostile" / "99_segfault.ipynb", sub)
    proc = subprocess.run(
        [sys.executable, "-m", "coursekit", "grade", str(sub), "--json", str(tmp_path / "g.json"), "--timeout", "20"],
        env=_env(),
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads((tmp_path / "g.json").read_text())[0]
    tasks = {t["id"]: t for t in report["tasks"]}
    assert tasks["99.add"]["status"] == "error" and "SIGSEGV" in tasks["99.add"]["message"]
    assert tasks["99.quat_product"]["status"] == "passed" and report["total"] == 4
    assert any("the kernel died in cell 4" in n for n in report["notes"])
