"""Independent tasks in this process, in a pool of processes or on a Ray cluster; results as they finish.

Dataset generation and the closed-loop and tracking evaluations split their work into tasks that depend
on their arguments alone (plain values, module-level functions: they pickle for processes and Ray), so
where a task runs does not change what it returns, given the same CPU thread count (:mod:`etsim.threads`).
"""

from __future__ import annotations

import ctypes
import functools
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from etsim.errors import EtsimError
from etsim.files import share_lock
from etsim.process import setup_process
from etsim.threads import set_cpu_threads

_PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h): the signal a process gets when its parent dies


def run_tasks(
    task: Callable[..., Any],
    args: list[tuple],
    *,
    workers: int = 1,
    ray_address: str | None = None,
    threads: int | None = None,
    lock: Path | None = None,
) -> Iterator[Any]:
    """``task(*a)`` for each ``a`` of ``args`` on Ray, in ``workers`` processes or here; results as they end.

    ``ray_address`` is a Ray cluster's address (``local``: start one on this machine). Each worker, and
    each Ray task, runs torch and numba on ``threads`` threads (default 1, since the workers use every
    core); here the process's count is set only when ``threads`` is given. Bad counts fail at the call.
    Pool workers die with this process; with ``lock`` (the run's :func:`etsim.files.run_lock`) they
    share it while they live, so a rerun cannot start while any of them still writes.
    """
    for what, value in (("workers", workers), ("threads", threads)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise EtsimError(f"{what} must be a positive integer, got {value!r}")
    return _results(task, args, workers, ray_address, threads, lock)


def _results(
    task: Callable[..., Any],
    args: list[tuple],
    workers: int,
    ray_address: str | None,
    threads: int | None,
    lock: Path | None,
) -> Iterator[Any]:
    """:func:`run_tasks`' generator."""
    if not args:
        return
    if ray_address is not None:
        yield from _run_on_ray(task, args, ray_address, threads or 1)
    elif workers > 1:
        ctx = multiprocessing.get_context("spawn")  # each worker makes its own GL context
        initargs = (os.getpid(), None if lock is None else str(lock))
        with ctx.Pool(min(workers, len(args)), initializer=_init_worker, initargs=initargs) as pool:
            yield from pool.imap_unordered(functools.partial(_in_worker, task, threads or 1), args)
            # The workers exit on their own: the with block's terminate() kills them, and a killed worker's
            # semaphores are left to the resource tracker, which warned of them after 2 of 3 runs.
            pool.close()
            pool.join()
    else:
        if threads is not None:
            set_cpu_threads(threads)
        for a in args:
            yield task(*a)


def _init_worker(parent: int, lock: str | None) -> None:
    """A pool worker's start: it dies with its parent, and shares the run's lock while it lives.

    A worker whose parent died before this ran (its parent is no longer ``parent``) exits at once, since
    a rerun may own the folder by now.
    """
    _die_with_parent()
    if (lock is not None and not share_lock(lock)) or os.getppid() != parent:
        os._exit(1)


def _die_with_parent() -> None:
    """Have this process killed when its parent dies: by Linux's PR_SET_PDEATHSIG, elsewhere by a thread."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            err = ctypes.get_errno()
            raise OSError(err, f"prctl(PR_SET_PDEATHSIG): {os.strerror(err)}")
    else:
        threading.Thread(target=_exit_when_orphaned, args=(os.getppid(),), daemon=True).start()


def _exit_when_orphaned(parent: int) -> None:
    """Poll the parent PID twice a second; exit the process the moment the parent is gone."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def _in_worker(task: Callable[..., Any], threads: int, a: tuple) -> Any:
    """A pool or Ray worker's call: the process set up as the command's, its threads set, then the task."""
    setup_process()
    set_cpu_threads(threads)
    return task(*a)


def _run_on_ray(task: Callable[..., Any], args: list[tuple], address: str, threads: int) -> Iterator[Any]:
    """The tasks as remote functions on the Ray cluster at ``address``, each holding ``threads`` CPUs."""
    try:
        import ray
    except ImportError as err:
        raise EtsimError("--ray needs the ray package: pip install 'etsim[ray]'") from err
    local = address == "local"
    # A local cluster's workers import etsim from where this process did (a cluster's have it installed).
    path = os.pathsep.join([str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")])
    ray.init(
        address=None if local else address,
        runtime_env={"env_vars": {"PYTHONPATH": path}} if local else None,
        ignore_reinit_error=True,
        log_to_driver=False,
    )
    remote = ray.remote(num_cpus=threads)(_in_worker)
    pending = [remote.remote(task, threads, a) for a in args]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        yield ray.get(ready[0])
