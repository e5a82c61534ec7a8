"""The exercise kinds of issue 14: answer tasks (predict, check yourself), debug tasks, difficulty and time.

Answer tasks are judged like the grader judges them: the committed value is returned by the function
the sandbox would call (``answers.answer_function``), and ``judge_task`` scores it. The solution
notebook's own answer cells give the answers (parsed from ``ck.grading.answer(...)`` calls, never
retyped here), so the tests fail if the notebook and the task module disagree. One end-to-end test
grades the solution and the released exercise of chapter 01 in the real sandbox.
"""

from __future__ import annotations

import ast
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_grading_groups import OTHER_SECRET, SECRET, grade, lookup_answers, solution

from coursekit.errors import GradingError
from coursekit.grading import answers
from coursekit.grading.release import release_text
from coursekit.grading.task import Case, Task
from coursekit.grading.tasks import all_tasks

REPO = Path(__file__).resolve().parents[1]
KINDS_CHAPTERS = ("01", "02", "02b", "03", "04", "05", "06", "07", "08", "09", "10")  # chapters done to issue 14; later chapters add themselves here
TASKS = {tid: t for tid, t in all_tasks().items() if tid.split(".")[0] in KINDS_CHAPTERS}
ANSWER_TASKS = sorted(t for t in TASKS if TASKS[t].kind == "answer")
DEBUG_TASKS = sorted(t for t in TASKS if TASKS[t].kind == "debug")


def _notebook(folder: str, chapter: str) -> dict:
    (path,) = sorted((REPO / folder).glob(f"{chapter}_*.ipynb"))
    return json.loads(path.read_text(encoding="utf-8"))


def _committed(nb: dict) -> dict:
    """``{task id: value}`` of every ``ck.grading.answer(id, value)`` call in a notebook's code cells."""
    found = {}
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        for node in ast.walk(ast.parse("".join(cell["source"]))):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "answer" and len(node.args) == 2:
                # the course's own notebook: its answers may be arithmetic such as 1/6
                value = eval(compile(ast.Expression(node.args[1]), "answer", "eval"), {"__builtins__": {}})  # noqa: S307
                found.setdefault(ast.literal_eval(node.args[0]), value)
    return found


def _given(nb: dict, name: str):
    """The function ``name`` as the exercise notebook gives it (a debug task's buggy original)."""
    ns = {"np": np}
    for cell in nb["cells"]:
        src = "".join(cell["source"])
        if cell["cell_type"] == "code" and f"def {name}(" in src:
            exec(compile(src, name, "exec"), ns)
    return ns[name]


def _answering(value):
    def committed(*args, **kwargs):
        return value

    return committed


# --------------------------------------------------------------------------- every chapter done


@pytest.mark.parametrize("chapter", KINDS_CHAPTERS)
def test_each_chapter_has_every_kind_and_takes_30_to_90_minutes(chapter):
    tasks = [t for t in TASKS.values() if t.id.startswith(chapter + ".")]
    kinds = {t.kind for t in tasks}
    assert {"implement", "debug", "answer"} <= kinds
    assert any(t.id.split(".")[1].startswith("predict") for t in tasks)
    assert 30 <= sum(t.minutes for t in tasks) <= 90
    assert all(t.difficulty in (1, 2, 3) for t in tasks)


@pytest.mark.parametrize("task_id", ANSWER_TASKS)
def test_the_solutions_answer_scores_full_and_the_exercise_commits_none(task_id):
    task = TASKS[task_id]
    chapter = task_id.split(".")[0]
    committed = _committed(_notebook("solutions", chapter))
    assert task_id in committed, f"solutions/{chapter}: no answer cell for {task_id}"
    for secret in (SECRET, OTHER_SECRET):
        r = grade(task, _answering(committed[task_id]), secret)
        assert (r.status, r.points) == ("passed", float(task.points)), r.message
    assert _committed(_notebook("exercises", chapter)).get(task_id, ...) is ..., "the exercise must not commit an answer"


@pytest.mark.parametrize("task_id", ANSWER_TASKS)
def test_a_wrong_answer_scores_zero(task_id):
    task = TASKS[task_id]
    spec = task.answer
    right = _committed(_notebook("solutions", task_id.split(".")[0]))[task_id]
    if isinstance(spec, answers.Choice):
        wrongs = [k for k in spec.options if k != right] + ["z", 3]
    elif isinstance(spec, answers.Number):
        wrongs = [right + 1, right - 1, "2", None]
    elif isinstance(spec, answers.Vector):
        wrongs = [np.asarray(right, dtype=float) + 0.01, np.zeros(spec.shape), [1, 2]]
    else:
        visible = task.visible_cases()[0].expected
        wrongs = [visible.value, f"{visible.value!r}", "r / R", "(r + 1) / R", "1 - r / R"]
    for wrong in wrongs:
        r = grade(task, _answering(wrong))
        assert r.points == 0 and r.status in ("failed", "error"), (wrong, r.message)


@pytest.mark.parametrize("task_id", [t for t in ANSWER_TASKS if TASKS[t].hidden_cases(SECRET)])
def test_an_expression_answers_hidden_bindings_from_the_secret(task_id):
    task = TASKS[task_id]
    at_home = {tuple(sorted(c.expected.names.items())) for c in [*task.visible_cases(), *task.hidden_cases(None), *task.hidden_cases(OTHER_SECRET)]}
    secret = [c for c in task.hidden_cases(SECRET) if tuple(sorted(c.expected.names.items())) not in at_home]
    assert secret
    # a constant (each visible case's value) passes at most the visible case it was taken from
    for case in task.visible_cases():
        assert grade(task, _answering(case.expected.value)).points == 0
        assert grade(task, _answering(repr(case.expected.value))).points == 0


# --------------------------------------------------------------------------- debug tasks


@pytest.mark.parametrize("task_id", DEBUG_TASKS)
def test_a_debug_task_the_fix_scores_full_the_given_bug_zero(task_id):
    task = TASKS[task_id]
    chapter = task_id.split(".")[0]
    for secret in (SECRET, OTHER_SECRET):
        assert grade(task, solution(task_id), secret).points == task.points
    buggy = _given(_notebook("exercises", chapter), task.function)
    r = grade(task, buggy)
    assert r.points == 0 and r.status == "failed", r.message
    assert any(c.passed for c in r.cases if not c.hidden), "a realistic bug passes some cases: the symptom shows in a few"
    # the feedback names the symptom, not the line: no code of the fix appears in it
    cell = next("".join(c["source"]) for c in _notebook("solutions", chapter)["cells"] if f"def {task.function}(" in "".join(c["source"]))
    region = cell.split("### BEGIN SOLUTION")[1].split("### END SOLUTION")[0]
    given = cell.split("### BEGIN GIVEN")[1].split("### END GIVEN")[0]
    code = [ln.strip().lstrip("# ") for ln in (region + given).splitlines() if ln.strip()]
    assert code and not any(ln in task.hint or ln.split("=")[0].strip() in task.hint.split() for ln in code), task.hint
    for what, table in lookup_answers(task):
        assert grade(task, table).points == 0, what


# --------------------------------------------------------------------------- the mechanics


def test_answer_in_the_sandbox_records_the_first_value_only(monkeypatch):
    import types

    main = types.ModuleType("__main__")
    monkeypatch.setitem(sys.modules, "__main__", main)
    monkeypatch.setenv("COURSEKIT_GRADING", "1")
    answers.answer("01.predict_pingpong", ...)
    assert not hasattr(main, answers.answer_function("01.predict_pingpong"))
    answers.answer("01.predict_pingpong", 3)
    answers.answer("01.predict_pingpong", 2)
    assert main.answer__01_predict_pingpong() == 3


def test_answer_in_the_kernel_explains_only_after_an_attempt(capsys):
    task = TASKS["01.predict_pingpong"]
    answers.answer("01.predict_pingpong", ...)
    out = capsys.readouterr().out
    assert "not answered yet" in out and task.explanation not in out
    answers.answer("01.predict_pingpong", -1)
    out = capsys.readouterr().out
    assert "[FAIL]" in out and "Explanation: " + task.explanation in out and "difficulty 2 of 3" in out
    answers.answer("01.nope", 1)
    assert "01.nope" in capsys.readouterr().out


def test_a_wrong_answer_is_not_told_to_try_again():
    # a prediction tried until it is right measures nothing: the report says what the grader scores
    wrong, right = answers.answer_report("01.predict_pingpong", -1), answers.answer_report("01.predict_pingpong", 2)
    assert "Fix the cases above" not in wrong and "runs these cases again" not in wrong
    assert "Read the explanation first" in wrong and "Read the explanation first" not in right
    assert wrong.index("grader scores the answer your notebook commits") < wrong.index("Explanation: ")
    assert right.count("the answer your notebook commits") == 1  # said once, not again beside the first answer


@given(st.integers(0, 50), st.integers(1, 50), st.floats(-1e3, 1e3, allow_nan=False))
def test_evaluate_agrees_with_python_arithmetic(r, R, x):
    names = {"r": r, "R": R, "x": x}
    for text, value in [("1 - (r + 1) / R", 1 - (r + 1) / R), ("abs(x) ** 2 - x * x", 0.0), ("min(r, R) // 1 % R", min(r, R) % R),
                        ("-x + sqrt(R) * pi", -x + math.sqrt(R) * math.pi)]:
        assert answers.evaluate(text, names) == pytest.approx(value, abs=1e-9)


@pytest.mark.parametrize("text", ["__import__('os').system('true')", "r.__class__", "[1][0]", "'a'", "lambda: 1", "f(1)",
                                  "q + 1", "9 ** 9 ** 9", "1 / 0", "r if R else 1", "x" * 300, 3.0])
def test_evaluate_refuses_anything_but_arithmetic(text):
    with pytest.raises(ValueError):
        answers.evaluate(text, {"r": 1, "R": 2})


def test_check_shows_a_rebuild_call_and_the_hint_once():
    from coursekit.grading.check import check_report

    def wrong(columns, rows, index, origin="bottom-left"):
        return np.zeros(2)

    text = check_report("01.uv_offset", wrong).text()
    assert "args, kwargs = ck.grading.case('01.uv_offset', 1); uv_offset(*args, **kwargs)" in text
    assert text.count("hint: ") == 1 and "difficulty 1 of 3, about 10 minutes" in text
    args, kwargs = answers.case("01.uv_offset", 1)
    assert (args, kwargs) == ((4, 4, 9), {"origin": "top-left"})
    with pytest.raises(GradingError, match="visible cases 1 to"):
        answers.case("01.uv_offset", 99)


def test_task_fields_are_validated():
    base = dict(id="99.x", function="x", points=1, visible=lambda rng: [Case((), {}, 1)])
    for bad in (dict(difficulty=4), dict(minutes=0), dict(kind="essay"), dict(kind="answer")):
        with pytest.raises(GradingError):
            Task(**base, **bad)


def test_release_uncomments_given_code_and_prints_task_lines():
    nb = {"cells": [
        {"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": 1, "source":
         "def f(x):\n    ### BEGIN SOLUTION\n    return x\n    ### END SOLUTION\n    ### BEGIN GIVEN\n    # return -x\n    ### END GIVEN\n"},
        {"cell_type": "markdown", "metadata": {}, "source": "## Task\n<!-- task 01.keyframe_at -->\n"}],
        "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    out = json.loads(release_text(json.dumps(nb))[0])
    assert out["cells"][0]["source"] == "def f(x):\n    return -x\n"
    assert out["cells"][1]["source"] == "## Task\n*Difficulty 3 of 3, about 20 minutes · 3 points · `01.keyframe_at`*\n"
    nb["cells"][0]["source"] = "### BEGIN GIVEN\nreturn -x\n### END GIVEN\n"
    with pytest.raises(GradingError, match="commented out"):
        release_text(json.dumps(nb))


# --------------------------------------------------------------------------- the real sandbox


@pytest.mark.skipif(shutil.which("bwrap") is None, reason="needs bubblewrap")
def test_chapter_01_in_the_sandbox_full_and_zero(tmp_path):
    out = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, "-m", "coursekit", "grade", "solutions/01_sprites.ipynb", "exercises/01_sprites.ipynb",
                           "--json", str(out), "--timeout", "120", "--quiet"], cwd=REPO, capture_output=True, text=True, timeout=900)
    assert out.exists(), proc.stderr[-2000:]
    reports = {Path(r["path"]).parent.name: r for r in json.loads(out.read_text())}
    sol, ex = reports["solutions"], reports["exercises"]
    assert sol["total"] == sol["max_total"] > 0, [(t["id"], t["message"]) for t in sol["tasks"] if t["status"] != "passed"]
    assert ex["total"] == 0
    by_id = {t["id"]: t for t in ex["tasks"]}
    assert all(by_id[t]["status"] == "not_attempted" for t in ANSWER_TASKS if t.startswith("01."))
    assert all(by_id[t]["status"] == "failed" for t in DEBUG_TASKS if t.startswith("01."))


def test_check_notes_a_function_that_overwrites_its_input_and_passes_it_a_copy():
    from coursekit.grading.check import check_report
    from coursekit.grading.tasks import get_task

    def forward_kinematics(parents, local):  # the student's first try: world aliases local
        world, solved = local, [p < 0 for p in parents]
        for _ in parents:  # n sweeps solve any order; whatever is left hangs below a cycle
            for i, p in enumerate(parents):
                if not solved[i] and solved[p]:
                    world[..., i, :, :] = world[..., p, :, :] @ local[..., i, :, :]
                    solved[i] = True
        if not all(solved):
            raise ValueError(f"node {solved.index(False)} hangs below a cycle")
        return world

    before = [np.array(c.args[1], copy=True) for c in get_task("04.forward_kinematics").visible_cases()]
    report = check_report("04.forward_kinematics", forward_kinematics)
    assert report.passed and len(report.notes) == 1 and "`local` in place" in report.notes[0]
    assert "note: your function changed its input `local`" in report.text()
    after = [c.args[1] for c in get_task("04.forward_kinematics").visible_cases()]
    assert all(np.array_equal(a, b) for a, b in zip(before, after)), "the task's own inputs must stay untouched"

    def copying(parents, local):
        return forward_kinematics(parents, np.array(local, dtype=float))

    assert check_report("04.forward_kinematics", copying).notes == []


@pytest.mark.parametrize("text, says", [("|l1 - l2|", "write |x| as abs(x)"), ("np.abs(l1 - l2)", "np.abs(...) is not one of the functions"),
                                        ("l1[0]", "Subscript is not allowed"), ("foo(l1)", "foo(...)")])
def test_an_expression_error_lists_what_is_allowed(text, says):
    with pytest.raises(ValueError, match=r"allowed: numbers, l1, l2, pi, .* abs, min, max") as err:
        answers.evaluate(text, {"l1": 1.0, "l2": 2.0})
    assert says in str(err.value)


def test_a_broken_chapter_module_does_not_break_another_chapters_check(monkeypatch):
    import importlib

    from coursekit.grading import tasks as registry

    real = importlib.import_module

    def broken(name, *args, **kwargs):
        if name.endswith(".ch10"):
            raise NameError("name 'Number' is not defined")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(registry.importlib, "import_module", broken)
    monkeypatch.setattr(registry, "_cache", None)
    assert registry.get_task("07.dls_step").id == "07.dls_step"
    with pytest.raises(GradingError, match="task module ch10 cannot be imported: NameError"):
        registry.get_task("10.lbs_batched")


@pytest.mark.parametrize("chapter", KINDS_CHAPTERS)
def test_the_lesson_asks_its_check_yourself_questions_and_leaves_the_answers_to_the_exercise(chapter):
    lesson = _notebook("notebooks", chapter)
    text = "\n".join("".join(c["source"]) for c in lesson["cells"] if c["cell_type"] == "markdown")
    section = text[text.index("Check yourself"):]
    assert f"exercises/{chapter}_" in section, "the Check yourself section links to the exercise"
    assert "<summary>Answers" not in text, "an answer printed next to its question makes the graded cell free"
    # every graded self-check's right option is in the exercise's cell, and nowhere in the lesson's markdown as an answer
    for t in TASKS.values():
        if t.id.startswith(chapter + ".self_") and isinstance(t.answer, answers.Choice):
            right = t.visible_cases()[0].expected
            assert t.answer.options[right] not in section, (t.id, "the lesson's section quotes the right option")


def test_a_check_shows_a_shaders_numbered_lines_once_however_long_the_drivers_log():
    gpu = pytest.importorskip("coursekit.gpu")
    if not gpu.available():
        pytest.skip(gpu.unavailable_reason())
    from coursekit.grading.check import check_report

    # a vec3 where a vec4 belongs: the driver then lists every overload of dot(), a log of 8 lines
    source = gpu.shader_source("dqs").replace("vec4 qp = texelFetch", "vec3 qp = texelFetch")
    line = next(i for i, text in enumerate(source.splitlines(), start=1) if "vec3 qp" in text)

    def dqs_on_gpu(vertices, joints, weights, skin):
        return gpu.skin_on_gpu("dqs", vertices, joints, weights, skin, source=source)

    text = check_report("10.dqs_shader", dqs_on_gpu).text()
    assert f"> {line} |     vec3 qp = texelFetch" in text, text
    assert text.count("ShaderError") == 1 and text.count("the same error as above") == 2
    assert "more lines of the log" in text


def test_every_task_builds_its_hidden_cases_for_many_secrets():
    # hidden cases are drawn from the instructor's secret; a rejection loop that some secret never leaves
    # would hang the grader, so every task is built for a spread of secrets
    for task in all_tasks().values():
        for i in range(8):
            assert isinstance(task.hidden_cases(f"key {i}".encode()), list), task.id
