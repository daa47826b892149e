"""A pool of Python worker processes for jobs that hold the GIL or a core (writing layers, builds).

Each worker is ``python -m usdfracture.usd.workers``, fed pickled calls on its stdin and answering on
its stdout, one call at a time; a thread of the parent feeds each. Unlike ``multiprocessing``'s
spawn start, nothing re-imports the caller's main module, so a script that calls the library
needs no ``if __name__ == "__main__"`` guard; unlike fork, no worker inherits OpenUSD's thread
pool in a broken state.

A call is (module name, function name, args); the function must be importable by name. A worker's
exception comes back as ``WorkerError`` with the worker's traceback text.

Workers die with their pool's process: on Linux the kernel sends each a SIGTERM when the parent
dies (``PR_SET_PDEATHSIG``, even a SIGKILLed parent), elsewhere a thread notices the parent gone
within ``_WATCH_SECONDS``. On SIGTERM a worker removes the staging folders of its unfinished saves
(``save.remove_active_staging``) and exits at once: not by an exception, which code it runs through
may swallow (OpenUSD's module import reports one as a warning and goes on), so no output appears
after its pool is gone. A pool closed early (the parent's own SIGTERM, an error) terminates its
workers the same way and kills those still running after ``_TERM_GRACE_SECONDS``.
"""
from __future__ import annotations

import os
import pickle
import queue
import struct
import subprocess
import sys
import threading
from concurrent.futures import Future
from typing import Callable

_HEADER = struct.Struct("<Q")  # length of the pickle that follows
_PARENT_ENV = "USDFRACTURE_WORKER_PARENT"  #: the pool process's pid, for the worker's watch
_WATCH_SECONDS = 0.5
_TERM_GRACE_SECONDS = 10.0


class WorkerError(RuntimeError):
    """A call failed in a worker process; the message carries its traceback."""


def _send(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)))
    stream.write(data)
    stream.flush()


def _receive(stream):
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    (size,) = _HEADER.unpack(head)
    return pickle.loads(stream.read(size))


class WorkerPool:
    """``workers`` processes running submitted calls; a context manager (closes them on exit).

    env: extra environment variables for the workers."""

    def __init__(self, workers: int, env: dict | None = None):
        self._jobs: queue.Queue = queue.Queue()
        self._env = {**os.environ, **(env or {}), _PARENT_ENV: str(os.getpid())}
        self._closing = False
        self._processes = [self._start() for _ in range(max(1, int(workers)))]
        self._threads = []
        for slot in range(len(self._processes)):
            thread = threading.Thread(target=self._feed, args=(slot,), daemon=True)
            thread.start()
            self._threads.append(thread)

    def _start(self) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", "usdfracture.usd.workers"], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, env=self._env)

    def submit(self, function: Callable, *args) -> Future:
        """Run ``function(*args)`` in a worker; the future holds its result. function: a module's
        top-level function (the worker imports it by its module and name); args: picklable."""
        if "." in function.__qualname__ or "<" in function.__qualname__:
            raise ValueError(f"{function.__qualname__}: a worker runs top-level functions of a module only")
        future: Future = Future()
        self._jobs.put((future, (function.__module__, function.__qualname__, args)))
        return future

    def _feed(self, slot: int) -> None:
        """Feed the worker in ``slot`` one call at a time; a worker that died (a crash in native
        code) fails its call and is replaced for the next one."""
        while True:
            item = self._jobs.get()
            if item is None:
                return
            future, call = item
            if not future.set_running_or_notify_cancel():
                continue
            proc = self._processes[slot]
            try:
                _send(proc.stdin, call)
                reply = _receive(proc.stdout)
                why = f"exit code {proc.wait()}" if reply is None else ""
            except OSError as e:  # a broken pipe: it died before reading the call
                reply, why = None, str(e)
            if reply is None:
                future.set_exception(WorkerError(f"the worker process stopped ({why})"))
                proc.kill()
                proc.wait()
                if self._closing:  # stopped by close(): no replacement
                    return
                self._processes[slot] = self._start()
            elif reply[0] == "ok":
                future.set_result(reply[1])
            else:
                future.set_exception(WorkerError(reply[1]))

    def close(self, cancel: bool = False) -> None:
        """Stop the workers once their queued calls are done (``cancel``: drop the queued ones and
        stop the workers now)."""
        if cancel:
            self._closing = True
            while True:
                try:
                    item = self._jobs.get_nowait()
                except queue.Empty:
                    break
                if item is not None:
                    item[0].cancel()
            _stop(self._processes)
        for _ in self._threads:
            self._jobs.put(None)
        for thread in self._threads:
            thread.join()
        for proc in self._processes:
            if proc.stdin:
                proc.stdin.close()
            proc.wait()
            if proc.stdout:
                proc.stdout.close()

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, kind, value, tb) -> None:
        self.close(cancel=kind is not None)


def _stop(processes: list) -> None:
    """SIGTERM each process (a worker then cleans up as it stops), SIGKILL what still runs after
    ``_TERM_GRACE_SECONDS``."""
    import time

    for proc in processes:
        if proc.poll() is None:
            proc.terminate()
    deadline = time.monotonic() + _TERM_GRACE_SECONDS
    for proc in processes:
        try:
            proc.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()


def _on_sigterm(signum, frame):
    """SIGTERM in a worker: remove what its unfinished saves staged and exit now."""
    save = sys.modules.get("usdfracture.usd.save")
    if save is not None:
        save.remove_active_staging()
    os._exit(143)


def _die_with_parent() -> None:
    """Make this worker receive SIGTERM when the pool's process dies: the kernel's parent-death
    signal on Linux, else a thread watching the parent's pid."""
    import signal

    parent = int(os.environ.get(_PARENT_ENV, "0") or 0)
    signal.signal(signal.SIGTERM, _on_sigterm)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, signal.SIGTERM, 0, 0, 0) == 0:  # PR_SET_PDEATHSIG
                if parent and os.getppid() != parent:  # the parent died before the prctl
                    os._exit(143)
                return
        except (OSError, AttributeError):  # no prctl here: watch instead
            pass
    if not parent:
        return

    def watch():
        import time

        while os.getppid() == parent:
            time.sleep(_WATCH_SECONDS)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True).start()


def _serve(stdin, stdout) -> None:
    """The worker's loop: read a call, run it, answer, until stdin closes."""
    import importlib
    import traceback

    while True:
        call = _receive(stdin)
        if call is None:
            return
        module, function, args = call
        try:
            result = getattr(importlib.import_module(module), function)(*args)
            reply = ("ok", result)
        except BaseException:  # every failure goes back to the caller, who raises it
            reply = ("error", traceback.format_exc())
        _send(stdout, reply)


if __name__ == "__main__":
    # the protocol owns the real stdout; what the jobs print goes to stderr
    channel = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    _die_with_parent()
    _serve(sys.stdin.buffer, channel)
