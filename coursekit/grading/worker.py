"""The grader's worker: ``python -m coursekit.grading.worker`` (speaks a private protocol on stdin/stdout).

It is a fresh process that the notebook's kernel never sees. It enters the sandbox, replaces the
reference implementations of every task by traps, rebuilds the submission's definitions statement
by statement, then calls each task's function on each case's arguments and sends back what the call
did. It never receives the expected answers: the grader judges the results in its own process.

Messages, both ways, are a 8-byte big-endian length and a pickle. The grader unpickles what comes
back with a restricted unpickler (:mod:`coursekit.grading.protocol`).
"""

from __future__ import annotations

import ast
import linecache
import os
import pickle
import sys
import types

from .traps import active, hits, install_traps

__all__ = ["main"]

def _send(out, message) -> None:
    data = pickle.dumps(message, protocol=5)
    out.write(len(data).to_bytes(8, "big") + data)
    out.flush()


def _receive(inp):
    head = inp.read(8)
    if len(head) < 8:
        raise EOFError("no job")
    return pickle.loads(inp.read(int.from_bytes(head, "big")))


def _exec_statements(job, ns: dict, out) -> None:
    for cell in job["cells"]:
        lines = cell["source"].splitlines(keepends=True)
        linecache.cache[cell["filename"]] = (len(cell["source"]), None, lines, cell["filename"])
        tree = ast.parse(cell["source"], filename=cell["filename"])
        for i in cell["keep"]:
            key = (cell["index"], i)
            if key in job["skip"]:
                continue
            _send(out, ("stmt", key))
            module = ast.Module(body=[tree.body[i]], type_ignores=[])
            error = None
            try:
                exec(compile(module, cell["filename"], "exec"), ns)
            except BaseException as exc:  # noqa: BLE001 - SystemExit in a class body, anything
                from .outcome import describe_exception

                try:
                    error = describe_exception(exc, {cell["filename"]})
                except BaseException:  # noqa: BLE001
                    error = type(exc).__name__
            _send(out, ("stmt_done", key, error))


def main() -> None:
    proto_in = os.fdopen(os.dup(0), "rb")
    proto_out = os.fdopen(os.dup(1), "wb")
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 0)
    os.dup2(devnull, 1)
    # the student's prints go nowhere; the protocol lives on the duplicated descriptors

    from .sandbox import enter

    enter()
    import numpy  # noqa: F401 - loaded before the student's code, like the references

    import coursekit  # noqa: F401

    from .outcome import call_function

    job = _receive(proto_in)
    sys.path = [p for p in sys.path if p not in ("", ".")]
    references = sorted({r for t in job["tasks"] for r in t["references"]})
    problems = install_traps(references)
    _send(proto_out, ("ready", problems))
    os.dup2(devnull, 2)

    module = types.ModuleType("submission")
    module.__file__ = "<submission>"
    sys.modules["submission"] = module
    ns = module.__dict__
    _exec_statements(job, ns, proto_out)
    _send(proto_out, ("loaded",))

    for t_index, task in enumerate(job["tasks"]):
        if t_index < job["start_task"]:
            continue
        _send(proto_out, ("task", t_index))
        func = ns.get(task["function"])
        if func is None or not callable(func):
            _send(proto_out, ("missing", t_index, func is not None))
            continue
        refs = set(task["references"])
        for c_index, blob in enumerate(task["cases"]):
            args, kwargs = pickle.loads(blob)
            with active(refs):
                outcome = call_function(func, args, kwargs)
            if hits():
                _send(proto_out, ("case", t_index, c_index, "forbidden", sorted(hits())[0], None, ()))
                break
            payload = None
            kind, message = outcome.kind, outcome.message
            if kind == "value":
                try:
                    payload = pickle.dumps(outcome.value, protocol=5)
                except BaseException as exc:  # noqa: BLE001 - generators, lambdas, hostile reducers
                    kind = "error"
                    message = (
                        f"the function returned a {type(outcome.value).__name__} that cannot be sent to the grader "
                        f"({type(exc).__name__}); return numbers, arrays, tuples or coursekit objects"
                    )
                else:
                    if len(payload) > job["max_result_bytes"]:
                        kind, payload = "error", None
                        message = f"the result is larger than {job['max_result_bytes'] // 2**20} MB"
            _send(proto_out, ("case", t_index, c_index, kind, message, payload, tuple(outcome.exc_types)))
            if kind == "forbidden" or (kind == "error" and not task["expects_raise"][c_index]):
                break  # the task scores 0 already; a memory or recursion bomb need not run 20 times
        _send(proto_out, ("task_done", t_index))
    _send(proto_out, ("done",))
    proto_out.flush()
    os._exit(0)  # skip interpreter teardown: a student's atexit handler or __del__ must not run


if __name__ == "__main__":
    main()
