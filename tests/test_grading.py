"""Unit tests of coursekit.grading: comparison, check, release, source extraction, the protocol.

The grader end to end (hostile submissions) is in test_grading_hostile.py; the CI gate over the real
chapters in test_grading_gate.py. A toy chapter "99" (tests/grading_fixtures/toy99.py) keeps these
tests independent of the real chapters.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import coursekit as ck
from coursekit.errors import GradingError
from coursekit.grading import Case, Raises, Task, check, check_report, compare_values
from coursekit.grading.compare import Mismatch, summarize
from coursekit.grading.release import exercise_is_pristine, release_all, release_notebook, release_text
from coursekit.grading.wire import WireError, decode, encode

FIXTURES = Path(__file__).parent / "grading_fixtures"
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def toy(monkeypatch):
    """Register the toy chapter 99 for this test; afterwards put back what check() trapped."""
    from coursekit.grading.traps import uninstall_traps

    original = ck.transforms.quat_multiply
    monkeypatch.syspath_prepend(str(FIXTURES))
    monkeypatch.setenv("COURSEKIT_TASK_MODULES", "toy99")
    monkeypatch.setenv("PYTHONPATH", str(FIXTURES) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    yield
    uninstall_traps()
    assert ck.transforms.quat_multiply is original and ck.quat_multiply is original


# --------------------------------------------------------------------------- compare


def test_compare_accepts_equal_within_tolerance():
    a = np.arange(12.0).reshape(3, 4)
    compare_values(a, a + 1e-10)
    compare_values((a, 2.0, "x", None, True), [a, 2.0 + 1e-12, "x", None, np.bool_(True)])
    compare_values({"K": a, "n": 3}, {"K": a.tolist(), "n": 3})
    compare_values(np.array([np.nan, 1.0]), np.array([np.nan, 1.0]))


def test_compare_reports_shape_mismatch():
    with pytest.raises(Mismatch, match=r"shape mismatch: expected shape \(4, 4\), got \(3, 4\)"):
        compare_values(np.eye(4), np.eye(4)[:3])


def test_compare_reports_largest_difference_and_where():
    e = np.zeros((2, 3, 4))
    a = e.copy()
    a[1, 2, 3] = 0.5
    a[0, 0, 0] = 0.1
    with pytest.raises(Mismatch) as info:
        compare_values(e, a, where="B")
    text = str(info.value)
    assert "B: 2 of 24 entries differ" in text and "largest difference 0.5 at [1, 2, 3]" in text


@settings(max_examples=40, deadline=None)
@given(
    shape=st.lists(st.integers(1, 5), min_size=1, max_size=3),
    seed=st.integers(0, 2**31 - 1),
    delta=st.floats(1e-3, 1e3),
)
def test_compare_finds_the_one_wrong_entry(shape, seed, delta):
    rng = np.random.default_rng(seed)
    e = rng.normal(size=shape)
    a = e.copy()
    idx = tuple(int(rng.integers(0, n)) for n in shape)
    a[idx] += delta
    with pytest.raises(Mismatch) as info:
        compare_values(e, a)
    assert f"at [{', '.join(map(str, idx))}]" in str(info.value)
    assert "1 of" in str(info.value)


def test_compare_ints_bools_strings_exactly():
    with pytest.raises(Mismatch, match="expected 3, got 4"):
        compare_values(3, 4)
    with pytest.raises(Mismatch, match="expected True, got False"):
        compare_values(True, False)
    with pytest.raises(Mismatch, match="expected a bool"):
        compare_values(True, 1)
    with pytest.raises(Mismatch):
        compare_values("lbs", "dqs")
    with pytest.raises(Mismatch, match="exactly"):
        compare_values(np.array([1, 2, 3]), np.array([1, 2, 4]))


def test_compare_nested_names_the_path():
    with pytest.raises(Mismatch, match=r"result\[1\]\['b'\]"):
        compare_values((1.0, {"a": 1.0, "b": np.ones(2)}), (1.0, {"a": 1.0, "b": np.zeros(2)}))
    with pytest.raises(Mismatch, match="expected 2 items, got 3"):
        compare_values((1.0, 2.0), (1.0, 2.0, 3.0))
    with pytest.raises(Mismatch, match="not convertible to numbers|expected an array"):
        compare_values(np.ones(3), "abc")
    with pytest.raises(Mismatch, match="NaN"):
        compare_values(np.ones(3), np.array([1.0, np.nan, 1.0]))


def test_compare_objects_field_by_field():
    p = ck.Pose.identity(3)
    q = p.copy()
    compare_values(p, q)
    q.translation[2, 1] = 1.0
    with pytest.raises(Mismatch, match=r"result\.translation: 1 of 9 entries differ.*at \[2, 1\]"):
        compare_values(p, q)
    with pytest.raises(Mismatch, match="expected a Pose, got ndarray"):
        compare_values(p, np.zeros((3, 3)))


def test_summarize_is_short():
    assert summarize(np.zeros((100, 4, 4))).startswith("array of shape (100, 4, 4), dtype float64")
    assert summarize(1.0) == "1.0" and summarize(np.float64(0.125)) == "0.125"
    assert len(summarize("x" * 1000)) <= 160

    class Evil:
        def __repr__(self):
            raise RuntimeError("no")

    assert summarize(Evil()) == "<Evil object>"


# --------------------------------------------------------------------------- check


def _add(a, b):
    return np.asarray(a, dtype=float) + np.asarray(b, dtype=float)


def test_check_all_passed_mentions_hidden_cases(toy, capsys):
    check("99.add", _add)
    out = capsys.readouterr().out
    assert "all 4 visible cases passed" in out and "4 more hidden cases" in out
    assert out.count("[pass]") == 4


def test_check_failure_shows_input_expected_actual_hint(toy, capsys):
    check("99.add", lambda a, b: np.asarray(a, dtype=float) - b)
    out = capsys.readouterr().out
    assert "[FAIL] two numbers" in out and "input: a=1.0, b=2.0" in out  # named after the parameters
    assert "expected 3.0, got -1.0" in out and "hint: numpy adds arrays entry by entry" in out
    assert "largest difference" in out and "Traceback" not in out


def test_check_report_in_a_notebook_wraps_between_words_and_keeps_the_text(toy):
    from coursekit.grading.check import CheckText

    text = check_report("99.add", lambda a, b: np.asarray(a, dtype=float) - b).text()
    shown = CheckText(text)
    assert repr(shown) == text == str(shown)  # text/plain is the printed report, unchanged
    html = shown._repr_html_()
    assert "break-all" not in html and "word-break:normal" in html
    assert html.count("<div style=") == len(text.splitlines())  # one block per line, its indent kept
    assert "<b style='color:#b00020'>[FAIL]</b> two numbers" in html
    assert "<b style='color:#1a7f37'>[pass]</b> two numbers" in CheckText(check_report("99.add", _add).text())._repr_html_()
    assert "<script" not in CheckText("<script>x</script>")._repr_html_()  # the report's text is escaped


def test_check_displays_html_in_a_kernel():
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_code_cell(
        "import coursekit as ck, numpy as np\n"
        "ck.grading.check('01.uv_offset', lambda *a, **k: np.zeros(2))")]
    NotebookClient(nb, timeout=120).execute()
    (out,) = nb.cells[0].outputs
    assert out.output_type == "display_data" and "ck-check" in out.data["text/html"]
    assert out.data["text/plain"].startswith("Check 01.uv_offset")


def test_check_stub_is_not_attempted(toy, capsys):
    def add(a, b):
        """Sum."""
        raise NotImplementedError

    def count_positive(x):
        raise NotImplementedError

    check("99.add", add)
    check("99.count_positive", count_positive)  # its Raises(TypeError) case must not spoil it
    out = capsys.readouterr().out
    assert out.count("not attempted yet") == 2


def test_check_exception_is_one_or_two_lines(toy, capsys):
    def add(a, b):
        return 1 / 0 + a

    check("99.add", add)
    out = capsys.readouterr().out
    assert "[ERROR] two numbers" in out and "ZeroDivisionError" in out
    assert "of add: `return 1 / 0 + a`" in out and "Traceback" not in out


@pytest.mark.parametrize(
    "func",
    [
        lambda a, b: sys.exit(1),
        lambda a, b: (_ for _ in ()).throw(KeyboardInterrupt()),
        lambda a, b: (_ for _ in ()).throw(MemoryError()),
        "not a function",
    ],
)
def test_check_never_raises(toy, capsys, func):
    check("99.add", func)
    out = capsys.readouterr().out
    assert out.startswith("Check 99.add")


def test_check_unknown_task_and_report_object(toy, capsys):
    check("99.nope", _add)
    assert "unknown task '99.nope'" in capsys.readouterr().out
    report = check_report("99.count_positive", lambda x: 0 if isinstance(x, str) else int(np.sum(np.asarray(x) > 0)))
    assert not report.passed and report.status == "failed"  # the string case must raise TypeError
    assert "expected TypeError to be raised" in report.text()
    assert check_report("99.add", _add).passed


def test_check_report_is_the_graders_task_result(toy):
    # one result type for a check cell and the grader: a TaskResult of CaseResults with one Status
    from coursekit.grading.judge import TaskRun, judge_task
    from coursekit.grading.outcome import call_function
    from coursekit.grading.results import CaseResult, Status, TaskResult
    from coursekit.grading.tasks import get_task

    def sub(a, b):
        return np.asarray(a, dtype=float) - b

    report = check_report("99.add", sub)
    assert type(report) is TaskResult and report.checked and report.status is Status.FAILED and not report.passed
    assert all(type(c) is CaseResult and isinstance(c.status, Status) and not c.hidden for c in report.cases)
    failed = [c for c in report.cases if not c.passed]
    assert failed and all(c.inputs.startswith("a=") and c.hint for c in failed)
    assert report.more_hidden == len(get_task("99.add").hidden_cases()) and report.points == 0.0
    assert report.to_dict()["cases"][0]["status"] in {s.value for s in Status} and str(report) == report.text()
    # the grader's result of the same task: the same types, JSON without the check-only keys
    task = get_task("99.add")
    case_list = [(c, False) for c in task.visible_cases()]
    run = TaskRun(outcomes={i: call_function(sub, c.args, c.kwargs) for i, (c, _) in enumerate(case_list)})
    graded = judge_task(task, case_list, run)
    assert type(graded) is TaskResult and not graded.checked and graded.status == report.status
    assert [c.status for c in graded.cases] == [c.status for c in report.cases]
    assert all("hint" not in c and "inputs" not in c for c in graded.to_dict()["cases"])
    assert check_report("99.nope", sub).status is Status.UNKNOWN_TASK


def test_check_recursion_bomb_is_quick_and_short(toy, capsys):
    def add(a, b):
        return add(a, b)

    check("99.add", add)
    out = capsys.readouterr().out
    assert "RecursionError" in out and len(out.splitlines()) < 30


# --------------------------------------------------------------------------- release


def _nb(cells):
    return {"cells": cells, "metadata": {"kernelspec": {"name": "python3"}}, "nbformat": 4, "nbformat_minor": 5}


def _code(src, i=0, outputs=None, tags=None):
    cell = {"cell_type": "code", "id": f"c{i}", "metadata": {"tags": tags or []}, "source": src, "outputs": outputs or [], "execution_count": 3}
    return cell


SOLVED = '''def f(x):
    """Double x."""
    # hint: multiply
    ### BEGIN SOLUTION
    y = 2 * x
    return y
    ### END SOLUTION
'''


def test_release_replaces_regions_keeps_everything_else():
    out = [{"output_type": "stream", "name": "stdout", "text": "hi"}]
    md = {"cell_type": "markdown", "id": "m", "metadata": {}, "source": "Answer:\n### BEGIN SOLUTION\nsecret\n### END SOLUTION\n"}
    nb = _nb([md, _code(SOLVED, 1, out, ["keep-me"]), _code("print(1)", 2, out)])
    text, regions = release_text(json.dumps(nb), "solutions/03_x.ipynb")
    assert regions == 2
    ex = json.loads(text)
    src = ex["cells"][1]["source"]
    assert src == 'def f(x):\n    """Double x."""\n    # hint: multiply\n    raise NotImplementedError\n'
    assert ex["cells"][0]["source"] == "Answer:\n*Your answer here.*\n"
    assert all(c.get("outputs", []) == [] and c.get("execution_count") is None for c in ex["cells"] if c["cell_type"] == "code")
    assert ex["cells"][1]["metadata"]["tags"] == ["keep-me"] and ex["cells"][2]["source"] == "print(1)"
    assert "secret" not in text and "2 * x" not in text
    assert ex["metadata"]["kernelspec"] == {"name": "python3"}
    assert exercise_is_pristine(text)
    again, _ = release_text(json.dumps(nb), "solutions/03_x.ipynb")
    assert again == text  # deterministic
    ns: dict = {}
    exec(src, ns)
    with pytest.raises(NotImplementedError):
        ns["f"](1)


def test_release_list_sources_and_nested_indentation():
    src = ["class A:\n", "    def g(self):\n", "        if True:\n", "            ### BEGIN SOLUTION\n", "            return 1\n", "            ### END SOLUTION\n"]
    ex = json.loads(release_text(json.dumps(_nb([_code(src)])))[0])
    assert ex["cells"][0]["source"] == ["class A:\n", "    def g(self):\n", "        if True:\n", "            raise NotImplementedError\n"]


@pytest.mark.parametrize(
    "src, message",
    [
        ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", r"line 2: `### BEGIN SOLUTION` has no matching"),
        ("def f():\n    return 1\n    ### END SOLUTION\n", r"line 3: `### END SOLUTION` without"),
        ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n", r"line 2: `### BEGIN SOLUTION` inside the region opened on line 1"),
    ],
)
def test_release_unmatched_markers_name_notebook_and_cell(src, message):
    nb = _nb([_code("x = 1", 0), _code(src, 7)])
    with pytest.raises(GradingError, match=r"solutions/04_y.ipynb: cell 1 \(id c7\): " + message):
        release_text(json.dumps(nb), "solutions/04_y.ipynb")


def _write(path: Path, nb) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(nb), encoding="utf-8")


def test_release_check_force_and_refusal(tmp_path):
    sol, ex = tmp_path / "solutions", tmp_path / "exercises"
    _write(sol / "03_a.ipynb", _nb([_code(SOLVED)]))
    assert [r.action for r in release_all(sol, ex, check=True)] == ["stale"]  # missing
    assert [r.action for r in release_all(sol, ex)] == ["written"]
    first = (ex / "03_a.ipynb").read_bytes()
    assert [r.action for r in release_all(sol, ex)] == ["unchanged"]
    assert [r.action for r in release_all(sol, ex, check=True)] == ["unchanged"]
    # the solution changes: the untouched exercise is stale and is simply rewritten
    _write(sol / "03_a.ipynb", _nb([_code(SOLVED.replace("Double", "Twice"))]))
    assert [r.action for r in release_all(sol, ex, check=True)] == ["stale"]
    assert [r.action for r in release_all(sol, ex)] == ["written"]
    assert (ex / "03_a.ipynb").read_bytes() != first
    # a student's work in exercises/ is not overwritten without --force
    student = json.loads((ex / "03_a.ipynb").read_text())
    student["cells"][0]["source"] = "def f(x):\n    return x + x\n"
    (ex / "03_a.ipynb").write_text(json.dumps(student))
    _write(sol / "03_a.ipynb", _nb([_code(SOLVED)]))
    r = release_notebook(sol / "03_a.ipynb", ex / "03_a.ipynb")
    assert r.action == "refused" and "changed since it was generated" in r.message and "--force" in r.message
    assert "x + x" in (ex / "03_a.ipynb").read_text()
    assert release_notebook(sol / "03_a.ipynb", ex / "03_a.ipynb", force=True).action == "written"
    assert (ex / "03_a.ipynb").read_bytes() == first
    (ex / "09_orphan.ipynb").write_text("{}")
    assert [r.action for r in release_all(sol, ex, check=True)] == ["unchanged", "orphan"]


def test_release_cli_exit_codes(tmp_path):
    sol = tmp_path / "solutions"
    _write(sol / "03_a.ipynb", _nb([_code(SOLVED)]))
    run = lambda *a: subprocess.run([sys.executable, "-m", "coursekit", "release", *a], cwd=tmp_path, capture_output=True, text=True)  # noqa: E731
    r = run("--check")
    assert r.returncode == 1 and "exercises/03_a.ipynb is missing" in r.stderr
    assert run().returncode == 0 and run("--check").returncode == 0
    _write(sol / "04_b.ipynb", _nb([_code("def f():\n    ### BEGIN SOLUTION\n")]))
    r = run()
    assert r.returncode == 1 and "04_b.ipynb: cell 0 (id c0): line 2" in r.stderr
    r = subprocess.run([sys.executable, "-m", "coursekit", "release", "--solutions", str(tmp_path / "none")], capture_output=True, text=True)
    assert r.returncode == 2


# --------------------------------------------------------------------------- the wire


def test_wire_round_trips_plain_data():
    value = (np.arange(6.0).reshape(2, 3), np.float32(1.5), {"a": [1, 2j], 3: None}, ck.Pose.identity(2),
             np.array([1, "x"], dtype=object), float("nan"), -float("inf"), 2**80, b"raw", "text", [True, False])
    tree = encode(value)
    json.dumps(tree, allow_nan=False)  # plain JSON, nothing else
    back = decode(json.loads(json.dumps(tree)))
    compare_values(value[:4], back[:4])
    assert back[4].tolist() == [1, "x"] and np.isnan(back[5]) and back[6] == -float("inf") and back[7] == 2**80
    assert back[8:] == (b"raw", "text", [True, False]) and isinstance(back[3], ck.Pose)


@settings(max_examples=30, deadline=None)
@given(shape=st.lists(st.integers(0, 4), max_size=3), dtype=st.sampled_from(["f8", "f4", "i8", "u1", "?", "c16"]), seed=st.integers(0, 2**31 - 1))
def test_wire_arrays_keep_shape_dtype_and_values(shape, dtype, seed):
    a = np.asarray(np.random.default_rng(seed).normal(size=shape) * 100).astype(dtype)
    b = decode(json.loads(json.dumps(encode(a))))
    assert b.dtype == a.dtype and b.shape == a.shape and np.array_equal(a, b)


def test_wire_refuses_code_and_unknown_classes():
    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    with pytest.raises(WireError, match="cannot be sent"):
        encode(Evil())
    with pytest.raises(WireError, match="larger than"):
        encode(np.zeros(2**18), max_bytes=2**20)
    # forged trees: a pickled array, a class outside coursekit, a grader class, an unknown tag
    import base64
    import io

    buf = io.BytesIO()
    np.save(buf, np.array([Evil()], dtype=object), allow_pickle=True)
    with pytest.raises((WireError, ValueError)):
        decode({"$npy": base64.b64encode(buf.getvalue()).decode()})
    for forged in ({"$object": "os:system", "fields": {}}, {"$object": "coursekit.grading.grader:Grader", "fields": {}},
                   {"$object": "coursekit.hierarchy:nope", "fields": {}}, {"$what": 1}, {"$dict": [[[1], 2]]}):
        with pytest.raises(WireError):
            decode(forged)
    deep = 1.0
    for _ in range(100):
        deep = [deep]
    with pytest.raises(WireError, match="deep"):
        encode(deep)


# --------------------------------------------------------------------------- stripping


def test_strip_plan_follows_private_helpers_but_keeps_shared_ones(toy):
    from coursekit.grading.strip import stripped_names

    names = stripped_names(["toy99.reference_add", "coursekit.ik.two_bone.two_bone", "coursekit.combine"])
    assert {"toy99.reference_add", "toy99._add_arrays", "coursekit.ik.two_bone.two_bone", "coursekit.ik.two_bone._planar",
            "coursekit.combine"} <= set(names)
    # an input check every function of the module uses is a building block, not the task: it stays
    assert not any(n.endswith("transforms._array") for n in stripped_names(["coursekit.transforms.quat_multiply"]))


def test_strip_builds_a_copy_whose_references_are_gone(toy, tmp_path):
    from coursekit.grading.strip import build_library

    lib, problems = build_library(tmp_path, ["coursekit.transforms.quat_multiply", "toy99.reference_add"], ["toy99"])
    assert problems == []
    source = (lib / "coursekit" / "transforms.py").read_text()
    original = Path(ck.transforms.__file__).read_text()
    assert "reference_called('coursekit.transforms.quat_multiply')" in source
    assert "def quat_rotate" in source and source != original
    assert not (lib / "coursekit" / "grading" / "grader.py").exists() and not (lib / "coursekit" / "grading" / "tasks" / "ch04.py").exists()
    script = (
        "import numpy as np, coursekit as ck, toy99\n"
        "from coursekit.grading import stub\n"
        "q = np.array([1.0, 0, 0, 0])\n"
        "print(np.allclose(ck.quat_rotate(q, np.ones(3)), 1))\n"
        "for f in (lambda: ck.quat_multiply(q, q), lambda: toy99.reference_add(1, 2), lambda: toy99._add_arrays(1, 2)):\n"
        "    try:\n"
        "        f(); print('ran')\n"
        "    except stub.ReferenceUnavailable as e:\n"
        "        print('stub', 'uses coursekit' in str(e))\n"
        "print(stub.calls())\n"
    )
    r = subprocess.run([sys.executable, "-S", "-c", script], env={"PYTHONPATH": os.pathsep.join([str(lib), *map(str, _site_paths())])},
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:4] == ["True", "stub True", "stub True", "stub True"], r.stdout
    assert "coursekit.transforms.quat_multiply" in r.stdout.split("\n")[4]


def _site_paths():
    import sysconfig

    return [sysconfig.get_paths()["purelib"]]


# --------------------------------------------------------------------------- judging


def test_judge_no_results_is_not_a_pass(toy):
    from coursekit.grading.judge import TaskRun, judge_task
    from coursekit.grading.outcome import Outcome
    from coursekit.grading.tasks import get_task

    task = get_task("99.count_positive")
    cases = [(c, False) for c in task.visible_cases()]
    assert judge_task(task, cases, TaskRun()).status == "error"  # nothing came back at all
    partial = TaskRun(outcomes={0: Outcome("value", 2)})
    r = judge_task(task, cases, partial)
    assert r.status == "error" and r.points == 0 and "sent no result" in r.message
    full = TaskRun(outcomes={0: Outcome("value", 2), 1: Outcome("value", 0), 2: Outcome("error", exc_types=("TypeError",))})
    assert judge_task(task, cases, full).status == "passed"


def test_judge_partial_credit_by_group(toy):
    from coursekit.grading.judge import TaskRun, judge_task
    from coursekit.grading.outcome import Outcome
    from coursekit.grading.tasks import get_task

    task = get_task("99.add")
    cases = [(c, False) for c in task.visible_cases()] + [(c, True) for c in task.hidden_cases(b"k" * 8)]
    outcomes = {i: Outcome("value", c.expected if c.group == "numbers" else -1.0) for i, (c, _) in enumerate(cases)}
    r = judge_task(task, cases, TaskRun(outcomes=outcomes))
    assert (r.status, r.points) == ("failed", 0.5) and "1 of 2 case groups passed" in r.message
    with pytest.raises(GradingError, match="sum to 3"):
        Task(id="98.g", function="g", points=2, visible=lambda rng: [], groups=(("a", 1), ("b", 2)))


def test_check_is_skipped_inside_the_grader(toy, capsys, monkeypatch):
    monkeypatch.setenv("COURSEKIT_GRADING", "1")
    check("99.add", lambda a, b: a + b)
    assert capsys.readouterr().out.strip() == "Check 99.add: skipped while grading"


def test_sandbox_command_isolates(tmp_path):
    from coursekit.grading import launcher

    if launcher.probe() is not None:
        pytest.skip(f"no sandbox here: {launcher.probe()}")
    (tmp_path / "job").mkdir()
    (tmp_path / "lib").mkdir()
    spec = launcher.SandboxSpec(lib=tmp_path / "lib", memory_mb=512)
    script = (  # noqa: UP031 (the script's own braces would need doubling for str.format)
        "import os, resource\n"
        "print(os.getuid() != 0, sorted(os.environ) == sorted(set(os.environ) - {'SECRET_TOKEN'}))\n"
        "print(os.path.exists(%r), os.path.exists(%r))\n"
        "print(sorted(p for p in os.listdir('/proc') if p.isdigit()))\n"
        "print(resource.getrlimit(resource.RLIMIT_AS)[0] == 512 * 2**20)\n"
        "for target in ('/usr/pwned', %r, '/opt/coursekit/lib/pwned'):\n"
        "    try:\n"
        "        open(target, 'w'); print('wrote', target)\n"
        "    except OSError:\n"
        "        pass\n"
        "open('/tmp/ok', 'w').write('x'); open(os.path.expanduser('~/ok'), 'w').write('x'); print('tmp ok')\n"
        "import ctypes\n"
        "if ctypes.CDLL(None, use_errno=True).unshare(0x10000000) == 0:\n"
        "    print('made a user namespace')\n"
    ) % (str(REPO / "solutions"), str(REPO / "coursekit" / "grading" / "grader.py"), str(REPO / "pwned"))
    fd = launcher._seccomp_fd()
    cmd, _ = launcher.command(spec, tmp_path, 0, ["-S", "-c", script], fd)
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "SECRET_TOKEN": "x"}, preexec_fn=launcher._limits(spec, 30),
                       pass_fds=(fd,) if fd is not None else ())
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "True True" and lines[1] == "False False"
    assert len(eval(lines[2])) <= 3  # bwrap's own init and this process: nothing of the host
    assert lines[3] == "True" and lines[4:] == ["tmp ok"], lines
    assert not (REPO / "pwned").exists()


# --------------------------------------------------------------------------- tasks registry


def test_registry_extension_and_duplicates(toy, monkeypatch, tmp_path):
    from coursekit.grading.tasks import all_tasks, get_task

    assert {"99.add", "99.quat_product", "99.count_positive"} <= set(all_tasks())
    assert get_task("99.add").points == 2
    (tmp_path / "dup99.py").write_text("from toy99 import TASKS\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("COURSEKIT_TASK_MODULES", "toy99,dup99")
    with pytest.raises(GradingError, match="defined twice"):
        all_tasks()
    monkeypatch.setenv("COURSEKIT_TASK_MODULES", "no_such_module_99")
    with pytest.raises(GradingError, match="cannot be imported"):
        all_tasks()


def test_task_defaults_still_work():
    t = Task(id="98.x", function="x", points=1, visible=lambda rng: [Case((1,), expected=1)])
    assert t.hidden_cases() == [] and t.compare is None and t.visible_cases()[0].expected == 1
    assert Raises(GradingError).name == "GradingError"


def test_check_warns_about_calling_the_reference(toy, capsys):
    import inspect

    def quat_product(a, b):
        return ck.quat_multiply(a, b)

    check("99.quat_product", quat_product)
    out = capsys.readouterr().out
    assert "calls coursekit.transforms.quat_multiply" in out and "0 points" in out
    # outside a check the trapped function works as before, with its own signature
    q = np.array([1.0, 0, 0, 0])
    assert np.allclose(ck.quat_multiply(q, q), q)
    assert list(inspect.signature(ck.quat_multiply).parameters)[:2] == ["a", "b"]
    assert not hasattr(ck.quat_multiply, "__wrapped__")
