"""Limits for the processes that run a student's code: the notebook kernel and the grading worker.

Both call :func:`enter` first thing, with the configuration the grader passes in the environment
variable ``COURSEKIT_SANDBOX`` (JSON). It

- caps the address space (``RLIMIT_AS``: a memory bomb gets ``MemoryError``), the size of any file
  written (``RLIMIT_FSIZE``), CPU seconds (a backstop behind the grader's wall-clock limits) and core
  dumps;
- adds a Python audit hook (PEP 578: it cannot be removed once added) that refuses, with
  ``PermissionError``: reading or listing the protected folders (the course's ``solutions/``, the
  submissions being graded); creating, writing, renaming or deleting files outside the process's own
  temporary working directory; starting processes (``subprocess``, ``os.system``, ``os.fork``,
  ``exec``/``spawn``); opening network connections (Python's ``socket``; the kernel talks to the
  grader through ZeroMQ, which is native code and unaffected); and looking up C functions that would bypass these rules through ``ctypes``.

This is defence in depth for one machine and one user account, not a security boundary: native code
(a C extension, or raw machine code through ctypes) can still do what the account can. The README
section "Teaching with this course" says what that means for an instructor.
"""

from __future__ import annotations

import json
import os
import sys

__all__ = ["enter", "config_from_env", "ENV_VAR"]

ENV_VAR = "COURSEKIT_SANDBOX"

_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND
_PATH_EVENTS_WRITE = {
    "os.remove": (0,),
    "os.rmdir": (0,),
    "os.rename": (0, 1),
    "os.truncate": (0,),
    "os.mkdir": (0,),
    "os.chmod": (0,),
    "os.chown": (0,),
    "os.link": (0, 1),
    "os.symlink": (1,),
    "os.utime": (0,),
    "os.chflags": (0,),
    "os.lchflags": (0,),
    "os.lchmod": (0,),
    "shutil.rmtree": (0,),
    "shutil.move": (0, 1),
    "shutil.copyfile": (1,),
    "shutil.copytree": (1,),
    "shutil.chown": (0,),
    "os.setxattr": (0,),
    "os.removexattr": (0,),
}
_PATH_EVENTS_READ = {"os.listdir": 0, "os.scandir": 0, "glob.glob": 0, "os.chdir": 0, "shutil.copyfile": 0, "shutil.copytree": 0}
_PROCESS_EVENTS = {
    "subprocess.Popen",
    "os.system",
    "os.exec",
    "os.posix_spawn",
    "os.spawn",
    "os.fork",
    "os.forkpty",
    "os.startfile",
    "pty.spawn",
}
_CTYPES_DENY = {
    "open", "open64", "openat", "openat64", "creat", "creat64", "fopen", "fopen64", "freopen",
    "unlink", "unlinkat", "rmdir", "rename", "renameat", "renameat2", "remove", "truncate", "truncate64",
    "system", "popen", "fork", "vfork", "clone", "clone3", "execv", "execve", "execvp", "execvpe", "execl",
    "execlp", "execle", "fexecve", "posix_spawn", "posix_spawnp", "syscall", "chmod", "chown", "link",
    "symlink", "mkdir", "name_to_handle_at", "open_by_handle_at", "connect", "bind", "socket",
}


def config_from_env() -> dict | None:
    raw = os.environ.get(ENV_VAR)
    if not raw:
        return None
    return json.loads(raw)


def _set_limits(cfg: dict) -> None:
    try:
        import resource
        import signal
    except ImportError:  # not POSIX: no rlimits; the wall-clock limits still apply
        return

    def cap(which, value):
        try:
            soft, hard = resource.getrlimit(which)
            value = int(value)
            if hard != resource.RLIM_INFINITY:
                value = min(value, hard)
            resource.setrlimit(which, (value, hard))
        except (ValueError, OSError):
            pass

    if cfg.get("memory_bytes"):
        cap(resource.RLIMIT_AS, cfg["memory_bytes"])
    if cfg.get("file_bytes"):
        # without this a write past the limit kills the process with SIGXFSZ instead of failing
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        cap(resource.RLIMIT_FSIZE, cfg["file_bytes"])
    if cfg.get("cpu_seconds"):
        cap(resource.RLIMIT_CPU, cfg["cpu_seconds"])
    cap(resource.RLIMIT_CORE, 0)


def _real(path) -> str | None:
    try:
        if isinstance(path, int):
            return None
        path = os.fsdecode(os.fspath(path))
    except TypeError:
        return None
    return os.path.realpath(path)


def _inside(path: str, roots: tuple[str, ...]) -> bool:
    return any(path == r or path.startswith(r.rstrip(os.sep) + os.sep) for r in roots)


def _install_hook(cfg: dict) -> None:
    protected = tuple(os.path.realpath(p) for p in cfg.get("protected", ()))
    protected_files = tuple(p for p in protected if not os.path.isdir(p))
    writable = tuple(os.path.realpath(p) for p in cfg.get("writable", ())) + ("/dev/null",)
    deny_processes = bool(cfg.get("deny_processes", True))
    deny_network = bool(cfg.get("deny_network", True))

    def refuse(what: str, path: str | None = None):
        where = f" ({path})" if path else ""
        raise PermissionError(f"not allowed while grading: {what}{where}")

    def check_read(path):
        real = _real(path)
        if real is not None and (_inside(real, protected) or real in protected_files):
            refuse("reading a protected file or folder", real)

    def check_write(path):
        real = _real(path)
        if real is not None and not _inside(real, writable):
            refuse("changing files outside the grading working directory", real)

    def hook(event: str, args: tuple) -> None:
        if event == "open":
            path, mode, flags = (tuple(args) + (None, None, None))[:3]
            if path is None or isinstance(path, int):
                return
            check_read(path)
            writing = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
                isinstance(flags, int) and flags & _WRITE_FLAGS
            )
            if writing:
                check_write(path)
            return
        if event in _PATH_EVENTS_READ:
            i = _PATH_EVENTS_READ[event]
            if len(args) > i and args[i] is not None:
                check_read(args[i])
        if event in _PATH_EVENTS_WRITE:
            for i in _PATH_EVENTS_WRITE[event]:
                if len(args) > i and args[i] is not None:
                    check_read(args[i])
                    check_write(args[i])
            return
        if deny_processes and (event in _PROCESS_EVENTS):
            refuse(f"starting a process ({event})")
        if deny_network and event in ("socket.connect", "socket.bind", "socket.sendto", "socket.sendmsg"):
            refuse(f"using the network ({event})")
        if event == "ctypes.dlsym" and len(args) > 1:
            name = args[1]
            if isinstance(name, bytes):
                name = name.decode(errors="replace")
            if isinstance(name, str) and name in _CTYPES_DENY:
                refuse(f"calling the C function {name!r} through ctypes")

    sys.addaudithook(hook)


def enter(cfg: dict | None = None) -> dict | None:
    """Apply the limits of ``cfg`` (default: read from ``COURSEKIT_SANDBOX``) to this process."""
    if cfg is None:
        cfg = config_from_env()
    if cfg is None:
        return None
    _set_limits(cfg)
    _install_hook(cfg)
    return cfg
