"""A fork server for the grader's kernels: fresh kernels without paying for Python's imports each time.

Starting an IPython kernel costs about a second of CPU, nearly all of it importing ipykernel, IPython,
numpy and coursekit. The zygote imports them once, never runs any student code, and forks a child
for every kernel the grader asks for. Each child is a fresh process: nothing of one submission
reaches the next, as with a new interpreter.

The same goes for the grader's workers. jupyter_client (or the grader, for a worker) launches a tiny
*shim* (:data:`SHIM`, ``python -S -c``) instead. The shim passes its arguments, working folder,
environment and standard streams to the zygote, forwards SIGINT/SIGTERM to the child (interrupting
a cell), and exits as the child exits, with its exit code or signal, so that whoever started the
shim sees the child's life through it. When the shim dies (killed on a timeout), the zygote kills
the child's whole session.

If anything here fails the shim exits with an error: the notebook run then only notes that the
kernel died. Grades never depend on the kernel (the grader rebuilds the functions from the source
in its own worker).
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["Zygote", "SHIM", "ENV_VAR"]

ENV_VAR = "COURSEKIT_ZYGOTE"

# run with `python -S -c SHIM`: stdlib only, no site, a few milliseconds. It hands its own stdin,
# stdout and stderr to the zygote (SCM_RIGHTS), then mirrors the child's exit code or signal.
SHIM = r"""
import json, os, resource, signal, socket, sys
path = os.environ.pop("COURSEKIT_ZYGOTE")
kind = os.environ.pop("COURSEKIT_ZYGOTE_KIND", "kernel")
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(path)
msg = json.dumps({"kind": kind, "argv": sys.argv[1:], "cwd": os.getcwd(), "env": dict(os.environ)}).encode() + b"\n"
socket.send_fds(s, [msg], [0, 1, 2])
pid = None
def forward(signum, frame):
    if pid is not None:
        try:
            os.kill(pid, signum)
        except OSError:
            pass
    if signum == signal.SIGTERM:
        os._exit(0)
signal.signal(signal.SIGINT, forward)
signal.signal(signal.SIGTERM, forward)
data = b""
while True:
    chunk = s.recv(4096)
    if not chunk:
        os._exit(3)
    data += chunk
    lines = data.split(b"\n")
    for line in lines[:-1]:
        word, value = line.split()
        if word == b"pid":
            pid = int(value)
        elif word == b"exit":
            code = int(value)
            if code < 0:
                resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
                signal.signal(-code, signal.SIG_DFL)
                os.kill(os.getpid(), -code)
            os._exit(code)
    data = lines[-1]
"""


def _child(request: dict, fds: list[int], listener: socket.socket) -> None:
    """In the forked child: become the kernel or worker the request asks for (never returns)."""
    try:
        listener.close()
        os.setsid()
        for sig in (signal.SIGCHLD, signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_DFL)
        for target, fd in enumerate(fds[:3]):
            os.dup2(fd, target)
        for fd in fds:
            if fd > 2:
                os.close(fd)
        cwd = request["cwd"]
        os.chdir(cwd)
        os.environ.clear()
        os.environ.update({k: v for k, v in request["env"].items() if not k.startswith(ENV_VAR)})
        # as if started with `python -m` in the child's folder, not in the grader's
        sys.path[0] = cwd
        if request.get("kind") == "worker":
            sys.argv = ["coursekit.grading.worker"]
            from .worker import main as worker_main

            worker_main()
        else:
            sys.argv = ["coursekit.grading.kernel", *request["argv"]]
            from .kernel import main

            main(request["argv"])
    except SystemExit as exc:
        os._exit(exc.code if isinstance(exc.code, int) else 1)
    except BaseException:  # noqa: BLE001 - a child must never return into the zygote's loop
        os._exit(1)
    os._exit(0)


def serve(path: str) -> None:
    """The zygote's loop: fork a child per request, report its exit, kill it when its shim is gone."""
    sys.modules.setdefault("debugpy", None)  # as in kernel.main: no debugger while grading
    import ipykernel.kernelapp  # noqa: F401 - the imports that every kernel and worker shares
    import IPython  # noqa: F401
    import numpy  # noqa: F401

    import coursekit  # noqa: F401
    from . import kernel, outcome, sandbox, traps, worker  # noqa: F401
    from .tasks import all_tasks

    try:
        # most lessons' solution notebooks draw a figure: pyplot's import is their largest start-up cost
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401

        import coursekit.viz  # noqa: F401
    except Exception:  # noqa: BLE001 - without matplotlib, kernels import it themselves
        pass

    try:
        import importlib

        for task in all_tasks().values():
            for ref in task.references:
                parts = ref.split(".")
                for cut in range(len(parts) - 1, 0, -1):
                    try:
                        importlib.import_module(".".join(parts[:cut]))
                        break
                    except ImportError:
                        continue
    except Exception:  # noqa: BLE001 - the workers will report a broken task module themselves
        pass

    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(64)
    children: dict[int, socket.socket] = {}  # child pid -> the connection to its shim
    parent = os.getppid()
    signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))
    try:
        _loop(listener, children, parent)
    finally:
        for pid in children:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass


def _receive(conn: socket.socket) -> tuple[dict, list[int]]:
    conn.settimeout(10)
    data, fds, _, _ = socket.recv_fds(conn, 1 << 20, 3)
    while not data.endswith(b"\n"):
        chunk = conn.recv(1 << 20)
        if not chunk:
            raise EOFError("incomplete request")
        data += chunk
    return json.loads(data), list(fds)


def _loop(listener: socket.socket, children: dict, parent: int) -> None:
    by_conn: dict[socket.socket, int] = {}
    while os.getppid() == parent:  # stop when the grader is gone
        ready, _, _ = select.select([listener, *by_conn], [], [], 0.1)
        for sock in ready:
            if sock is listener:
                conn, _ = listener.accept()
                fds: list[int] = []
                try:
                    request, fds = _receive(conn)
                    pid = os.fork()
                    if pid == 0:
                        for other in by_conn:
                            other.close()
                        conn.close()
                        _child(request, fds, listener)
                    conn.settimeout(None)
                    conn.sendall(f"pid {pid}\n".encode())
                    children[pid] = conn
                    by_conn[conn] = pid
                except Exception:  # noqa: BLE001 - a broken request: its shim exits with an error
                    conn.close()
                finally:
                    for fd in fds:
                        os.close(fd)
            else:
                # a shim never sends after its request: readable means it died
                pid = by_conn.pop(sock)
                try:
                    os.killpg(pid, signal.SIGKILL)
                except OSError:
                    pass
                sock.close()
        while True:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
            conn = children.pop(pid, None)
            if conn is not None and conn in by_conn:
                by_conn.pop(conn)
                code = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
                try:
                    conn.sendall(f"exit {code}\n".encode())
                except OSError:
                    pass
                conn.close()
            try:
                os.killpg(pid, signal.SIGKILL)  # whatever the child left behind in its session
            except OSError:
                pass


class Zygote:
    """Start the fork server for one grading run; ``path`` is its socket (None if it failed)."""

    def __init__(self, env: dict | None = None):
        self._dir = tempfile.mkdtemp(prefix="coursekit-zygote-")
        os.chmod(self._dir, 0o700)
        self.path: str | None = str(Path(self._dir) / "socket")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "coursekit.grading.zygote", self.path],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            cwd=self._dir,
            env=env,
            start_new_session=True,
        )
        deadline = time.monotonic() + 60
        while not os.path.exists(self.path):
            if self._proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                self.path = None
                return
            time.sleep(0.02)

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        import shutil

        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


if __name__ == "__main__":
    serve(sys.argv[1])
