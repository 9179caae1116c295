"""Calls run in forked processes, in parallel with the caller (``optnano run`` on several cores).

Two shapes, one result type (:class:`Job`):

- :func:`fork_call` forks now and calls ``fn(*args)`` in the child, which has everything the
  caller had (nothing is pickled on the way in: figures' drawing closures, a designed
  controller); the result comes back pickled.
- :class:`Worker` forks once and then runs the calls it is sent, in order (arguments and
  results pickled), so that what it loaded first (matplotlib, numba's kernels) serves every
  later call; :attr:`Job.ref` hands one call's result, kept in the worker, to a later call.

Without ``fork`` (not Linux, one core, ``OPTNANO_WORKERS=0``, or ``parallel=False``) every call
runs in the caller at once, with the same results and the same exceptions, raised by
:meth:`Job.result`.

Exceptions raised in a child reach the caller from :meth:`Job.result` as the same type with the
same message (the child's traceback is added as a note).  Children ignore SIGINT: the caller
receives Ctrl-C and ends them with :meth:`Job.kill` / :meth:`Worker.kill`, which is what
:class:`Workers` does when its block ends with an exception, so that nothing outlives an
interrupted command.
"""

from __future__ import annotations

import gc
import os
import pickle
import shutil
import signal
import struct
import sys
import tempfile
import traceback
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Callable, Iterator

__all__ = ["parallel_default", "fork_call", "Job", "Kept", "Worker", "Workers", "WorkerDied"]

#: the environment variable that turns the worker processes off (``0``) for debugging
ENV_SWITCH = "OPTNANO_WORKERS"

#: the caller's ends of every worker's pipes: a new child closes them, so that a worker sees the
#: end of its job pipe when its caller ends, whoever else was forked after it
_CALLER_FDS: set[int] = set()


class WorkerDied(RuntimeError):
    """A worker process ended without answering (killed, or crashed in native code)."""


def parallel_default() -> bool:
    """Whether calls go to forked processes: Linux with ``fork``, at least two usable cores, and
    ``OPTNANO_WORKERS`` not ``0``."""
    if os.environ.get(ENV_SWITCH, "").strip() == "0":
        return False
    if not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return cores >= 2


def _fork() -> int:
    """``os.fork`` with the caller's buffered output flushed first (a child never writes it)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    # what exists now goes to the collector's permanent generation, in the child and (until the
    # fork is made) here: the child's collections then never walk the inherited objects, which
    # would write to every one of them and copy the whole inherited heap page by page
    gc.freeze()
    pid = -1
    try:
        with warnings.catch_warnings():  # Python 3.12+ warns about forking with threads alive
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
    finally:
        if pid != 0:
            gc.unfreeze()
    return pid


#: prctl(2) option: the signal a process receives when the thread that forked it ends
_PR_SET_PDEATHSIG = 1


def _in_child(parent: int) -> None:
    """What every child does first: it dies with its parent (so that killing a worker also ends
    the calls it forked, and nothing outlives a killed command); Ctrl-C is the caller's to
    handle; other workers' pipes are closed."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - Linux has prctl
        pass
    if os.getppid() != parent:  # the parent ended before prctl: so do we
        os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _own_streams()
    for fd in list(_CALLER_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _CALLER_FDS.clear()


def _own_streams() -> None:
    """The child's ``sys.stdout``/``sys.stderr`` write straight to file descriptors 1 and 2:
    the caller's stream objects may be redirected (a test's StringIO) or belong to threads that
    the child does not have (a notebook kernel's), and a warning in a worker must still show."""
    for name, fd in (("stdout", 1), ("stderr", 2)):
        try:
            setattr(sys, name, open(fd, "w", buffering=1, closefd=False, encoding="utf-8",
                                    errors="backslashreplace"))
        except OSError:
            setattr(sys, name, open(os.devnull, "w", encoding="utf-8"))


def _outcome(call: Callable[[], Any]) -> tuple[bool, Any]:
    """``(True, value)`` or ``(False, exception)``, the exception made picklable."""
    try:
        return True, call()
    except BaseException as exc:  # noqa: BLE001 - every failure goes back to the caller
        try:
            exc.add_note("in a worker process:\n" + "".join(traceback.format_exception(exc)))
            pickle.dumps(exc)
            return False, exc
        except Exception:  # noqa: BLE001 - an exception that does not pickle
            return False, RuntimeError(f"{type(exc).__name__}: {exc}")


def _dumps(outcome: tuple[bool, Any]) -> bytes:
    try:
        return pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:  # noqa: BLE001 - a result that does not pickle
        return pickle.dumps((False, TypeError(f"the worker's result does not pickle ({exc})")))


def _loads(data: bytes) -> Any:
    ok, value = pickle.loads(data)
    if not ok:
        raise value
    return value


def _dump(path: Path, outcome: tuple[bool, Any]) -> None:
    tmp = path.with_suffix(".part")
    tmp.write_bytes(_dumps(outcome))
    os.replace(tmp, path)


def _load(path: Path) -> Any:
    data = path.read_bytes()
    path.unlink(missing_ok=True)
    return _loads(data)


@dataclass(frozen=True)
class Kept:
    """An argument standing for an earlier call's result, kept in the worker that made it
    (a call given the result of one that failed raises that failure)."""

    job: int


@dataclass(frozen=True)
class _Failed:
    error: BaseException


def _resolve(kept: dict[int, Any], args: tuple[Any, ...],
             kwargs: dict[str, Any]) -> tuple[list[Any], dict[str, Any]]:
    """``args`` and ``kwargs`` with every :class:`Kept` replaced by its kept result."""

    def one(a: Any) -> Any:
        if not isinstance(a, Kept):
            return a
        value = kept[a.job]
        if isinstance(value, _Failed):
            raise value.error
        return value
    return [one(a) for a in args], {k: one(v) for k, v in kwargs.items()}


def _bound(fn: Callable[..., Any], kept: dict[int, Any], args: tuple[Any, ...],
           kwargs: dict[str, Any]) -> Callable[[], Any]:
    """``fn`` with its arguments, the kept ones resolved when it is called."""

    def call() -> Any:
        a, kw = _resolve(kept, args, kwargs)
        return fn(*a, **kw)
    return call


class Job:
    """A call made in another process (or already made, inline)."""

    def __init__(self, result: Callable[[], Any], kill: Callable[[], None] = lambda: None,
                 ref: Kept | None = None) -> None:
        self._get, self._kill, self._done = result, kill, False
        self._value: Any = None
        self.ref = ref

    @classmethod
    def inline(cls, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Job:
        """The call made now, in this process; its exception is raised by :meth:`result`."""
        try:
            value = fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - raised again by result()
            error = exc

            def fail() -> Any:
                raise error
            return cls(fail)
        return cls(lambda: value)

    def result(self) -> Any:
        """The call's return value (waits for it); raises what the call raised."""
        if not self._done:
            self._value = self._get()
            self._done = True
        return self._value

    def kill(self) -> None:
        """End the call's process now, if it still runs."""
        self._kill()


def fork_call(fn: Callable[..., Any], *args: Any, parallel: bool | None = None,
              **kwargs: Any) -> Job:
    """``fn(*args, **kwargs)`` in a child forked now (inputs inherited, not pickled)."""
    if not (parallel_default() if parallel is None else parallel):
        return Job.inline(fn, *args, **kwargs)
    box = tempfile.TemporaryFile()  # unnamed: nothing to leave behind, whatever happens
    parent = os.getpid()
    pid = _fork()
    if pid == 0:  # the child: the call, its outcome into the file, and out (never returns)
        try:
            _in_child(parent)
            box.write(_dumps(_outcome(lambda: fn(*args, **kwargs))))
            box.flush()
        finally:
            os._exit(0)
    state = {"pid": pid}

    def wait() -> Any:
        try:
            _, status = os.waitpid(pid, 0)
            state["pid"] = 0
            box.seek(0)
            data = box.read()
            if os.waitstatus_to_exitcode(status) != 0 or not data:
                raise WorkerDied(f"the forked call {getattr(fn, '__name__', fn)} ended without "
                                 f"a result (exit status {os.waitstatus_to_exitcode(status)}).")
            return _loads(data)
        finally:
            box.close()

    def kill() -> None:
        _end(state["pid"])
        state["pid"] = 0
        box.close()

    return Job(wait, kill)


def _end(pid: int) -> None:
    """SIGKILL ``pid`` (a child of ours) and reap it."""
    if pid <= 0:
        return
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass


_NOTICE = struct.Struct("<q")

#: the signal that raises a worker's priority back to its caller's (see Worker.submit)
_PROMOTE = signal.SIGUSR1
#: how much lower a background call runs (nice increment)
BACKGROUND_NICE = 10


class _Priority:
    """A worker's priority: lowered for background calls where it can be raised again, and
    raised for good by :data:`_PROMOTE` (the caller then waits for what is queued)."""

    def __init__(self) -> None:
        self.base = os.getpriority(os.PRIO_PROCESS, 0)
        self.promoted = False
        self.can_raise = self._try_raise()
        signal.signal(_PROMOTE, self._promote)

    def _try_raise(self) -> bool:
        """Whether this process may raise its priority (CAP_SYS_NICE): lowered by one and
        raised back; without the capability the process stays one step lower."""
        try:
            os.setpriority(os.PRIO_PROCESS, 0, self.base + 1)
            os.setpriority(os.PRIO_PROCESS, 0, self.base)
            return True
        except OSError:
            return False

    def _promote(self, _signum: int, _frame: Any) -> None:
        self.promoted = True
        if self.can_raise:
            os.setpriority(os.PRIO_PROCESS, 0, self.base)

    @contextmanager
    def lowered(self, background: bool) -> Iterator[None]:
        low = background and self.can_raise and not self.promoted
        if low:
            os.setpriority(os.PRIO_PROCESS, 0, self.base + BACKGROUND_NICE)
            if self.promoted:  # promoted while lowering: raised again
                os.setpriority(os.PRIO_PROCESS, 0, self.base)
        try:
            yield
        finally:
            if low:
                os.setpriority(os.PRIO_PROCESS, 0, self.base)


class Worker:
    """A forked process running the calls it is sent, in order.

    Parameters
    ----------
    name : str
        For messages.
    parallel : bool, optional
        False: run every call inline (default :func:`parallel_default`).
    """

    def __init__(self, name: str, parallel: bool | None = None) -> None:
        self.name = name
        self.parallel = parallel_default() if parallel is None else parallel
        self._next = 0
        self._kept: dict[int, Any] = {}  # inline mode: the kept results (or _Failed)
        self._answered: set[int] = set()
        self._pid = 0
        if not self.parallel:
            return
        self._dir = Path(tempfile.mkdtemp(prefix="optnano-worker-"))
        jobs_r, self._jobs_w = os.pipe()
        self._done_r, done_w = os.pipe()
        parent = os.getpid()
        # the promotion signal waits (blocked) until the child has its handler
        held = signal.pthread_sigmask(signal.SIG_BLOCK, {_PROMOTE})
        pid = _fork()
        if pid == 0:
            try:
                os.close(self._jobs_w)
                os.close(self._done_r)
                _in_child(parent)
                self._serve(jobs_r, done_w, held)
            finally:
                os._exit(0)
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        os.close(jobs_r)
        os.close(done_w)
        self._pid = pid
        _CALLER_FDS.update((self._jobs_w, self._done_r))

    # -- the child ---------------------------------------------------------------------------

    def _serve(self, jobs_r: int, done_w: int, mask: set[Any]) -> None:
        kept: dict[int, Any] = {}
        priority = _Priority()
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a promotion already sent lands now
        while True:
            head = _read_exactly(jobs_r, _NOTICE.size)
            if head is None:
                return  # the caller closed the pipe: no more work
            (job,) = _NOTICE.unpack(head)
            fn, args, kwargs, keep, background = pickle.loads(
                (self._dir / f"{job}.in").read_bytes())
            with priority.lowered(background):
                ok, value = _outcome(_bound(fn, kept, args, kwargs))
            if keep:
                kept[job] = value if ok else _Failed(value)
                value = None if ok else value
            _dump(self._dir / f"{job}.out", (ok, value))
            os.write(done_w, _NOTICE.pack(job))

    # -- the caller --------------------------------------------------------------------------

    def submit(self, fn: Callable[..., Any], *args: Any, keep: bool = False,
               background: bool = False, **kwargs: Any) -> Job:
        """Queue ``fn(*args, **kwargs)`` (``fn`` a module-level function; arguments may be
        :attr:`Job.ref` of this worker's earlier calls).

        ``keep``: the result stays in the worker (for later calls, through the job's ``ref``)
        and :meth:`Job.result` returns None.  ``background``: work done ahead of need, run at
        a lower priority (nice +10) where the worker can raise it again afterwards, so that it
        takes only the CPU the caller leaves; the first call submitted without it raises the
        worker's priority back at once (the calls ahead of it are then on the way to a result
        the caller waits for).
        """
        job = self._next
        self._next += 1
        if not self.parallel:
            done = Job.inline(_bound(fn, self._kept, args, kwargs))
            if keep:
                try:
                    self._kept[job] = done.result()
                    done = Job(lambda: None)
                except Exception as exc:  # noqa: BLE001 - raised again by the job's result()
                    self._kept[job] = _Failed(exc)
            return Job(done.result, ref=Kept(job))
        (self._dir / f"{job}.in").write_bytes(
            pickle.dumps((fn, args, kwargs, keep, background), protocol=pickle.HIGHEST_PROTOCOL))
        os.write(self._jobs_w, _NOTICE.pack(job))
        if not background and self._pid > 0:
            try:
                os.kill(self._pid, _PROMOTE)
            except ProcessLookupError:
                pass  # ended: the result says why
        return Job(lambda: self._wait(job), self.kill, ref=Kept(job))

    def _wait(self, job: int) -> Any:
        while job not in self._answered:
            head = _read_exactly(self._done_r, _NOTICE.size)
            if head is None:
                status = self._reap()
                raise WorkerDied(f"the {self.name} worker process ended without answering "
                                 f"(exit status {status}).")
            self._answered.add(_NOTICE.unpack(head)[0])
        return _load(self._dir / f"{job}.out")

    def _reap(self) -> int | None:
        if self._pid <= 0:
            return None
        _, status = os.waitpid(self._pid, 0)
        self._pid = 0
        return os.waitstatus_to_exitcode(status)

    def close(self) -> None:
        """No more calls: the worker ends once it has answered the queued ones (waited for)."""
        if not self.parallel or self._pid <= 0:
            return
        self._close_fds()
        self._reap()
        shutil.rmtree(self._dir, ignore_errors=True)

    def kill(self) -> None:
        """End the worker now (queued calls are dropped)."""
        if not self.parallel:
            return
        _end(self._pid)
        self._pid = 0
        self._close_fds()
        shutil.rmtree(self._dir, ignore_errors=True)

    def _close_fds(self) -> None:
        for fd in (self._jobs_w, self._done_r):
            if fd in _CALLER_FDS:
                _CALLER_FDS.discard(fd)
                os.close(fd)


def _read_exactly(fd: int, n: int) -> bytes | None:
    """``n`` bytes from ``fd``, or None at its end."""
    data = b""
    while len(data) < n:
        chunk = os.read(fd, n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


class Workers:
    """Named workers for a block: closed (waited for) when it ends normally, killed when it
    ends with an exception (Ctrl-C included), so that none outlives it."""

    def __init__(self, parallel: bool | None = None) -> None:
        self.parallel = parallel_default() if parallel is None else parallel
        self._workers: list[Worker] = []

    def start(self, name: str) -> Worker:
        """A new worker (forked now)."""
        w = Worker(name, self.parallel)
        self._workers.append(w)
        return w

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for w in self._workers:
            if kind is None:
                w.close()
            else:
                w.kill()
