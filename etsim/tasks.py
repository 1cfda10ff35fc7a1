"""Independent tasks in this process, in a pool of processes or on a Ray cluster; results as they finish.

Dataset generation and the closed-loop and tracking evaluations split their work into tasks that depend
on their arguments alone (plain values, module-level functions: they pickle for processes and Ray), so
where a task runs does not change what it returns, given the same CPU thread count (:mod:`etsim.threads`).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from etsim.errors import EtsimError
from etsim.threads import set_cpu_threads


def run_tasks(
    task: Callable[..., Any],
    args: list[tuple],
    *,
    workers: int = 1,
    ray_address: str | None = None,
    threads: int | None = None,
) -> Iterator[Any]:
    """``task(*a)`` for each ``a`` of ``args`` on Ray, in ``workers`` processes or here; results as they end.

    ``ray_address`` is a Ray cluster's address (``local``: start one on this machine). Each worker, and
    each Ray task, runs torch and numba on ``threads`` threads (default 1, since the workers use every
    core); here the process's count is set only when ``threads`` is given. Bad counts fail at the call.
    """
    for what, value in (("workers", workers), ("threads", threads)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise EtsimError(f"{what} must be a positive integer, got {value!r}")
    return _results(task, args, workers, ray_address, threads)


def _results(
    task: Callable[..., Any], args: list[tuple], workers: int, ray_address: str | None, threads: int | None
) -> Iterator[Any]:
    """:func:`run_tasks`' generator."""
    if not args:
        return
    if ray_address is not None:
        yield from _run_on_ray(task, args, ray_address, threads or 1)
    elif workers > 1:
        ctx = multiprocessing.get_context("spawn")  # each worker makes its own GL context
        with ctx.Pool(min(workers, len(args))) as pool:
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


def _in_worker(task: Callable[..., Any], threads: int, a: tuple) -> Any:
    """A pool or Ray worker's call: its thread count set, then the task."""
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
