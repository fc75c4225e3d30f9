"""Run one student file in a separate, limited process and talk to it in plain data.

The grader never imports student code. Each check starts a fresh process
(:mod:`exercises.child`) in a temporary folder that holds only a copy of the student file
and the child script, with:

* limits: wall clock (enforced here, the process is killed), CPU time (RLIMIT_CPU), address
  space (RLIMIT_AS), file size (RLIMIT_FSIZE) and, once it runs as ``nobody``, the number of
  processes (RLIMIT_NPROC);
* the strongest isolation the machine allows (:func:`isolation`):
  ``namespaces``: as root with util-linux: ``unshare --pid --fork --kill-child --mount``, so
  every process the submission forks dies with it (even one that escaped its process group),
  the instructor's folder is hidden under an empty tmpfs, and ``setpriv`` drops to ``nobody``
  so that the submission cannot write the grader's files or read root-only ones;
  ``process-group``: elsewhere (macOS, containers that forbid namespaces): a new session whose
  whole process group is killed, and the rlimits. Grading then says so in its report.
* replies read with caps on their size; anything but one JSON line per request is a failure.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import json
import os
import resource
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

CHILD = Path(__file__).with_name("child.py")
NOBODY = 65534
MAX_REPLY_BYTES = 20_000_000
MAX_LOG_BYTES = 20_000


@dataclass(frozen=True)
class Limits:
    """Per-check limits: wall clock [s], CPU time [s], address space [MiB]."""

    wall_s: float = 20.0
    cpu_s: int = 15
    memory_mib: int = 2048


class Failure(Exception):
    """The student process did not return data for a request; ``kind`` says why."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@functools.lru_cache(maxsize=1)
def isolation() -> str:
    """'namespaces' when unshare + setpriv work here as root, else 'process-group'."""
    if os.name != "posix" or not hasattr(os, "geteuid") or os.geteuid() != 0:
        return "process-group"
    if not (shutil.which("unshare") and shutil.which("setpriv")):
        return "process-group"
    probe = ["unshare", "--pid", "--fork", "--kill-child", "--mount", "--mount-proc",
             "setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", "true"]
    try:
        ok = subprocess.run(probe, capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.SubprocessError):
        ok = False
    return "namespaces" if ok else "process-group"


def _child_env(home: str) -> dict:
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": home, "TMPDIR": home,
           "PYTHONHASHSEED": "0", "PYTHONDONTWRITEBYTECODE": "1", "MPLBACKEND": "Agg",
           "LANG": "C.UTF-8"}
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    return env


def _limit(limits: Limits, drop: bool):
    def apply() -> None:
        os.setsid()
        mem = limits.memory_mib * 2**20
        resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
        resource.setrlimit(resource.RLIMIT_CPU, (limits.cpu_s, limits.cpu_s + 1))
        resource.setrlimit(resource.RLIMIT_FSIZE, (2**24, 2**24))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        if drop:
            resource.setrlimit(resource.RLIMIT_NPROC, (64, 64))
    return apply


class StudentProcess:
    """One student file in one isolated process; :meth:`request` sends inputs, returns data.

    Args:
        student_file: the submission's ``<exercise>.py``.
        forbidden: (module, attribute) pairs the runtime guard replaces.
        limits: the limits of this process (the wall clock covers its whole life).
        hide: folders to hide from the student (the instructor's files), where possible.
    """

    def __init__(self, student_file: Path, forbidden, limits: Limits, hide=()):
        self.limits, self.mode = limits, isolation()
        self.folder = Path(tempfile.mkdtemp(prefix="hmac-grade-"))
        os.chmod(self.folder, 0o755)
        shutil.copyfile(student_file, self.folder / "submission.py")
        shutil.copyfile(CHILD, self.folder / "child.py")
        for f in self.folder.iterdir():
            os.chmod(f, 0o644)
        home = self.folder / "home"
        home.mkdir()
        drop = self.mode == "namespaces"
        if drop:
            os.chown(home, NOBODY, NOBODY)
        python = [sys.executable, "-I", str(self.folder / "child.py")]
        if drop:
            mounts = "".join(f'mount -t tmpfs -o size=1k,mode=000 none "{h}" && '
                             for h in hide if Path(h).is_dir())
            cmd = ["unshare", "--pid", "--fork", "--kill-child", "--mount", "--mount-proc",
                   "sh", "-c", mounts + 'exec "$@"', "sh",
                   "setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", *python]
        else:
            cmd = python
        self.deadline = time.monotonic() + limits.wall_s
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, cwd=self.folder, env=_child_env(str(home)),
                                     preexec_fn=_limit(limits, drop))
        self._log = bytearray()
        self._log_thread = threading.Thread(target=self._drain_stderr, daemon=True)
        self._log_thread.start()
        self._buffer = b""
        header = {"file": str(self.folder / "submission.py"), "forbidden": [list(f) for f in forbidden]}
        self._send(header)

    def _drain_stderr(self) -> None:
        for chunk in iter(lambda: self.proc.stderr.read1(65536), b""):
            room = MAX_LOG_BYTES - len(self._log)
            if room > 0:
                self._log += chunk[:room]

    def _send(self, obj) -> None:
        try:
            self.proc.stdin.write((json.dumps(obj) + "\n").encode())
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass  # the process is gone; the read below reports how it ended

    def request(self, op: str, args: dict, arrays=(), **names):
        """Send one request; return the reply's value, or raise :class:`Failure`."""
        self._send({"op": op, "args": args, "arrays": list(arrays), **names})
        line = self._read_line()
        try:
            reply = json.loads(line)
        except (ValueError, RecursionError):
            raise Failure("protocol", "the submission wrote something other than a reply "
                                      "on the reply channel") from None
        if not isinstance(reply, dict) or "ok" not in reply:
            raise Failure("protocol", "the reply is not a reply object")
        if reply["ok"] is not True:
            kind = str(reply.get("error", "error"))
            where = f" ({reply['where']})" if reply.get("where") else ""
            raise Failure(kind, f"{kind}{where}: {reply.get('message', '')}"[:400])
        return reply.get("value")

    def _read_line(self) -> bytes:
        fd = self.proc.stdout.fileno()
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while b"\n" not in self._buffer:
                left = self.deadline - time.monotonic()
                if left <= 0:
                    self.kill()
                    raise Failure("timeout", f"took longer than the {self.limits.wall_s:g} s wall-clock limit")
                if not sel.select(timeout=min(left, 0.5)):
                    continue
                chunk = os.read(fd, 1 << 20)
                if not chunk:
                    raise self._ended()
                self._buffer += chunk
                if len(self._buffer) > MAX_REPLY_BYTES:
                    self.kill()
                    raise Failure("protocol", "the reply is larger than the grader accepts")
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line

    def _ended(self) -> Failure:
        try:
            code = self.proc.wait(timeout=max(0.1, self.deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.kill()
            return Failure("exit", "closed its output without replying")
        if code < 0:
            name = signal.Signals(-code).name
            why = {"SIGXCPU": f"ran past the {self.limits.cpu_s} s CPU-time limit",
                   "SIGKILL": "was killed (CPU or memory limit)",
                   "SIGSEGV": "crashed (segmentation fault; perhaps out of memory)"}.get(name, f"died of {name}")
            return Failure("killed", why)
        return Failure("exit", f"exited with status {code} before returning a result "
                               "(sys.exit / os._exit in the submission?)")

    def log(self) -> str:
        return self._log.decode(errors="replace")

    def kill(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                self.proc.kill()
            except ProcessLookupError:
                pass
        self.proc.wait()

    def close(self) -> None:
        """End the process (and, with namespaces, everything it forked); remove the folder."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=0.5)
        except subprocess.TimeoutExpired:
            pass
        self.kill()
        self._log_thread.join(timeout=1.0)
        for stream in (self.proc.stdout, self.proc.stderr):
            stream.close()
        shutil.rmtree(self.folder, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
