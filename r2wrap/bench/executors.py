"""Where grid runs execute: a local process pool or Ray tasks, behind one small interface.

The driver (:mod:`r2wrap.bench.runner`) decides what runs, retries and records; an executor only
starts a job (:func:`r2wrap.bench.worker.run_job`), says which jobs have ended, and stops them all.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from typing import Any, Protocol

from r2wrap._validate import check_optional_int
from r2wrap.errors import DependencyNotInstalled, InvalidParameterError

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "RayExecutor", "make_executor"]

EXECUTORS: tuple[str, ...] = ("local", "ray")


class Executor(Protocol):
    """What the driver needs from an executor."""

    slots: int
    """How many jobs may run at once."""

    def submit(self, job: dict[str, Any]) -> Any:
        """Start ``run_job(job)``; returns a handle."""

    def wait(self, timeout: float) -> list[tuple[Any, dict[str, Any]]]:
        """The handles that ended within ``timeout`` seconds, each with its outcome."""

    def stop(self) -> None:
        """Stop every job now (their runs resume from their last checkpoint next time)."""

    def close(self) -> None:
        """Release the workers."""


def _died(job: dict[str, Any], why: str) -> dict[str, Any]:
    return {"name": job["name"], "status": "failed", "error": why, "traceback": None, "retry": True}


class LocalExecutor:
    """A pool of ``jobs`` worker processes (spawned, one torch thread each).

    Note:
        A worker killed from outside (out of memory, ``kill -9``) breaks a ``ProcessPoolExecutor``:
        every job then running is reported failed (and retried by the driver) and a new pool starts.
    """

    def __init__(self, jobs: int) -> None:
        self.slots = int(jobs)
        self._pool = self._new_pool()
        self._jobs: dict[cf.Future[dict[str, Any]], dict[str, Any]] = {}

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        from r2wrap.bench.worker import init_worker

        ctx = multiprocessing.get_context("spawn")  # no fork of a driver holding threads
        return cf.ProcessPoolExecutor(max_workers=self.slots, mp_context=ctx, initializer=init_worker)

    def submit(self, job: dict[str, Any]) -> Any:
        from r2wrap.bench.worker import run_job

        future = self._pool.submit(run_job, job)
        self._jobs[future] = job
        return future

    def wait(self, timeout: float) -> list[tuple[Any, dict[str, Any]]]:
        if not self._jobs:
            return []
        done, _ = cf.wait(list(self._jobs), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        out = []
        broken = False
        for future in done:
            job = self._jobs.pop(future)
            try:
                out.append((future, future.result()))
            except cf.process.BrokenProcessPool:
                broken = True
                out.append((future, _died(job, "the worker process died (killed, or out of memory)")))
            except Exception as exc:  # pickling errors and the like: the job never ran
                out.append((future, _died(job, f"{type(exc).__name__}: {exc}")))
        if broken:
            for future, job in list(self._jobs.items()):
                out.append((future, _died(job, "the worker pool broke while this run was going")))
            self._jobs.clear()
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
        return out

    def _terminate(self) -> None:
        # ProcessPoolExecutor has no public way to end its workers (Python 3.14 adds terminate_workers)
        for proc in list((getattr(self._pool, "_processes", None) or {}).values()):
            if proc.is_alive():
                proc.terminate()

    def stop(self) -> None:
        for future in self._jobs:
            future.cancel()
        self._terminate()
        self._jobs.clear()
        self._pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor:
    """The jobs as Ray tasks, one CPU each.

    Note:
        ``address=None`` starts a local Ray instance with ``jobs`` CPUs; ``"auto"`` (or
        ``ray://host:10001``) joins a running cluster, whose CPUs set how many run at once. Every
        task writes its run folder at the path the driver gives, so the nodes need a shared
        filesystem with the driver (or a single machine).
    """

    def __init__(self, jobs: int | None, address: str | None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise DependencyNotInstalled('ray is not installed; run `pip install "r2wrap[ray]"`') from exc
        self._ray = ray
        kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address is None:
            kwargs["num_cpus"] = int(jobs or os.cpu_count() or 1)
        try:
            ray.init(address=address, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise InvalidParameterError(f"cannot start or join Ray at --address {address!r}: {exc}") from None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.slots = min(int(jobs), cpus) if jobs else cpus
        from r2wrap.bench.worker import run_job

        # the runner retries itself (once, resuming from the checkpoint), so Ray does not
        self._remote = ray.remote(num_cpus=1, max_retries=0)(run_job)
        self._jobs: dict[Any, dict[str, Any]] = {}

    def submit(self, job: dict[str, Any]) -> Any:
        import sys

        # Ray workers start with the driver's folder on sys.path, not the rest of it: a task given
        # as module:Class must import in the worker as it does here
        ref = self._remote.remote({**job, "sys_path": [p for p in sys.path if p]})
        self._jobs[ref] = job
        return ref

    def wait(self, timeout: float) -> list[tuple[Any, dict[str, Any]]]:
        if not self._jobs:
            return []
        ready, _ = self._ray.wait(list(self._jobs), num_returns=len(self._jobs), timeout=timeout)
        out = []
        for ref in ready:
            job = self._jobs.pop(ref)
            try:
                out.append((ref, self._ray.get(ref)))
            except Exception as exc:  # the worker died (RayTaskError, WorkerCrashedError, ...)
                out.append((ref, _died(job, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")))
        return out

    def stop(self) -> None:
        for ref in list(self._jobs):
            try:
                self._ray.cancel(ref, force=True)
            except Exception:  # already finished
                pass
        self._jobs.clear()
        self.close()

    def close(self) -> None:
        if self._ray.is_initialized():
            self._ray.shutdown()


def make_executor(kind: str, jobs: int | None, address: str | None = None) -> Executor:
    """The executor named ``kind`` (one of :data:`EXECUTORS`).

    Raises:
        InvalidParameterError: an unknown kind, ``jobs`` < 1, or ``address`` with ``local``.
        DependencyNotInstalled: ``ray`` without Ray installed.
    """
    if kind not in EXECUTORS:
        raise InvalidParameterError(f"`--executor` should be one of {EXECUTORS}. Received {kind!r}")
    check_optional_int("--jobs", jobs)
    if kind == "local":
        if address is not None:
            raise InvalidParameterError("`--address` is for `--executor ray`; the local executor takes none")
        return LocalExecutor(jobs or os.cpu_count() or 1)
    return RayExecutor(jobs, address)
