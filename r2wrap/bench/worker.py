"""One grid run inside an executor's worker: train, resume or skip, and never raise.

Both executors call :func:`run_job` with a plain dict (picklable, and the same for a process pool
and a Ray task), so the run is the same whichever executor runs it.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
import traceback
from pathlib import Path
from typing import Any

from r2wrap.errors import InvalidParameterError

__all__ = ["LOG_NAME", "init_worker", "run_job", "run_state"]

#: The file in each run folder that collects the run's output (the trainer's lines, warnings).
LOG_NAME = "bench.log"
# Options that may differ between the grid and a run folder's config.yaml without making it another run.
_FREE = ("steps", "run_dir", "progress", "threads")


def init_worker() -> None:
    """Prepare a worker process: one thread for torch/BLAS, and Ctrl-C left to the driver."""
    import signal

    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver stops the workers itself


def run_state(run_dir: str | Path, config: dict[str, Any]) -> str:
    """Where a run folder stands against the run the grid asks for.

    Returns:
        ``"finished"`` (complete at ``config['steps']`` or more), ``"resumable"`` (a checkpoint to
        continue from), or ``"new"`` (nothing to keep).

    Raises:
        InvalidParameterError: the folder holds a run with other settings than the grid's.
    """
    from r2wrap.training.checkpoint import latest_checkpoint
    from r2wrap.training.run import RunFolder

    folder = RunFolder(run_dir)
    if not folder.config_yaml.is_file():
        return "new"
    stored = folder.read_config().get("options", {})
    changed = sorted(k for k in set(stored) | set(config) if k not in _FREE and stored.get(k) != config.get(k))
    if changed:
        raise InvalidParameterError(
            f"the run folder {str(folder.path)!r} holds a run with other settings ({changed}: "
            f"{[stored.get(k) for k in changed]} there, {[config.get(k) for k in changed]} in the grid); "
            "remove the folder or choose another --out"
        )
    try:
        summary = json.loads(folder.summary_json.read_text())
    except (OSError, ValueError):
        summary = {}
    if summary.get("complete") and int(summary.get("num_timesteps", 0)) >= int(config["steps"]):
        return "finished"
    return "resumable" if latest_checkpoint(folder.checkpoints) is not None else "new"


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Train (or resume) one run of a grid; the outcome as a dict, errors included, never raised.

    Args:
        job: ``{"name": str, "run_dir": str, "config": dict}`` (``config`` without ``run_dir``),
            and ``"sys_path"``: entries to add to ``sys.path`` (the driver's, for Ray workers).

    Returns:
        ``{"name", "status": "done" | "failed", "error", "traceback", "final_success_rate",
        "seconds", "pid", "retry"}``; ``retry`` is False for errors another attempt cannot fix
        (bad settings, a folder holding another run).
    """
    import sys

    start = time.perf_counter()
    sys.path += [p for p in job.get("sys_path", ()) if p not in sys.path]
    out: dict[str, Any] = {"name": job["name"], "pid": os.getpid(), "error": None, "traceback": None}
    run_dir = Path(job["run_dir"])
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        with open(run_dir / LOG_NAME, "a") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            print(f"--- {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} pid {os.getpid()}", flush=True)
            out.update(_train(job, run_dir))
    except Exception as exc:  # the driver reports it and goes on with the grid
        out.update(
            status="failed",
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
            retry=not isinstance(exc, InvalidParameterError),
        )
        with contextlib.suppress(OSError):
            (run_dir / "error.txt").write_text(out["traceback"])
    out["seconds"] = round(time.perf_counter() - start, 1)
    return out


def _train(job: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    from r2wrap.training.config import TrainConfig
    from r2wrap.training.trainer import train

    config = {**job["config"], "run_dir": str(run_dir), "progress": False, "threads": 1}
    state = run_state(run_dir, config)
    if state == "finished":
        summary = json.loads((run_dir / "summary.json").read_text())
        return {"status": "done", "final_success_rate": summary.get("final_success_rate"), "state": state}
    cfg = TrainConfig.from_dict(config)
    result = train(cfg, resume=state == "resumable", echo=lambda msg: print(msg, flush=True))
    (run_dir / "error.txt").unlink(missing_ok=True)
    return {"status": "done", "final_success_rate": result.final_success_rate, "state": state}
