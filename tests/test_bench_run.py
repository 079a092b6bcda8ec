"""``r2wrap bench run`` on tiny grids: local pool and Ray agree, reruns skip, kills resume, crashes are reported."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.errors import InvalidParameterError

pytest.importorskip("stable_baselines3")

from r2wrap.bench.grid import expand_grid
from r2wrap.bench.results import TIMING_COLUMNS
from r2wrap.bench.runner import run_grid
from r2wrap.bench.tidy import code_commit

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent


class CoinEnv(gym.Env[np.ndarray, np.ndarray]):
    """Success on a step drawn at each reset, only if ``action[0] > -0.5``: the curve shows the policy."""

    def __init__(self, max_episode_steps: int = 8, crash_after: int | None = None, marker: str | None = None) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.limit, self.t, self.goal, self.total = max_episode_steps, 0, 0, 0
        self.crash_after, self.marker = crash_after, marker

    def _obs(self) -> np.ndarray:
        return np.array([self.goal, self.t, self.goal - self.t], dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t, self.goal = 0, int(self.np_random.integers(2, 10))
        return self._obs(), {"success": False}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self.t += 1
        self.total += 1
        if self.crash_after is not None and self.total > self.crash_after:
            # with a marker file: crash only the first time (a flaky run, fixed by the retry)
            if self.marker is None or not Path(self.marker).exists():
                if self.marker is not None:
                    Path(self.marker).write_text("crashed once")
                raise RuntimeError("boom: the env broke")
        success = self.t == self.goal and float(action[0]) > -0.5
        return self._obs(), float(success), False, self.t >= self.limit and not success, {"success": success}


TASK = "test_bench_run:CoinEnv"
TINY = {"learning_starts": 20, "net_arch": [8], "batch_size": 8, "buffer_size": 1000}


def _grid(**changes: Any) -> dict[str, Any]:
    grid: dict[str, Any] = {
        "name": "tiny",
        "tasks": [TASK],
        "methods": ["r2"],
        "seeds": [0, 1],
        "steps": 40,
        "eval_every": 20,
        "eval_episodes": 2,
        "checkpoint_every": 20,
        "set": TINY,
        "sweep": {"horizon": [1, 2]},
    }
    grid.update(changes)
    return grid


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for column in TIMING_COLUMNS:  # the columns that measure time
            r.pop(column, None)
    return rows


@pytest.fixture(scope="module")
def pool() -> Any:
    """One process pool for the module: its workers import torch and SB3 once."""
    from r2wrap.bench.executors import LocalExecutor

    ex = LocalExecutor(2)
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def local_grid(tmp_path_factory: pytest.TempPathFactory, pool: Any) -> Path:
    out = tmp_path_factory.mktemp("local")
    outcome = run_grid(expand_grid(_grid()), out, executor=pool, progress=False, echo=lambda _m: None)
    assert outcome.exit_code == 0 and len(outcome.done) == 4 and not outcome.failed
    return out


def test_local_grid_writes_one_folder_per_run_and_results(local_grid: Path) -> None:
    names = sorted(p.parent.relative_to(local_grid).as_posix() for p in local_grid.rglob("summary.json"))
    assert names == [f"test_bench_run-CoinEnv/r2-horizon{h}-seed{s}" for h in (1, 2) for s in (0, 1)]
    rows = _rows(local_grid / "results.csv")
    assert len(rows) == 4 * 3  # 4 runs × evaluations at 0, 20, 40
    assert {(json.loads(r["swept"])["horizon"], r["seed"], r["step"]) for r in rows} == {
        (h, s, st) for h in (1, 2) for s in "01" for st in ("0", "20", "40")
    }
    # each finished run's source.txt names the commit of the code that ran it (+dirty: with changes)
    assert all(re.fullmatch(r"[0-9a-f]{40}(\+dirty)?|r2wrap .+", r["commit"]) for r in rows), rows[0]["commit"]
    assert code_commit().split("+")[0] == rows[0]["commit"].split("+")[0]
    config = (local_grid / "test_bench_run-CoinEnv/r2-horizon2-seed1/config.yaml").read_text()
    assert "horizon: 2" in config and "threads: 1" in config
    status = json.loads((local_grid / "bench-status.json").read_text())
    assert {s["state"] for s in status.values()} == {"finished"}


def test_rerun_keeps_every_finished_run(local_grid: Path, pool: Any) -> None:
    before = {p: p.stat().st_mtime_ns for p in local_grid.rglob("summary.json")}
    outcome = run_grid(expand_grid(_grid()), local_grid, executor=pool, progress=False, echo=lambda _m: None)
    assert len(outcome.skipped) == 4 and not outcome.done
    assert {p: p.stat().st_mtime_ns for p in local_grid.rglob("summary.json")} == before


def test_finished_runs_merge_into_a_results_table_kept_elsewhere(local_grid: Path, pool: Any, tmp_path: Path) -> None:
    from r2wrap.bench.results import RunRecord
    from r2wrap.bench.tidy import read_results_csv, write_results_csv

    table = tmp_path / "kept" / "results.csv"
    other = RunRecord("elsewhere/sac-seed0", "t", "sac", 0, {}, [{"step": "0", "success_rate": "0.5"}], True)
    write_results_csv(table, [other])
    lines: list[str] = []
    outcome = run_grid(
        expand_grid(_grid()), local_grid, executor=pool, progress=False, echo=lines.append, results_csv=table
    )
    assert len(outcome.skipped) == 4 and f"{table}: 4 runs added, 0 replaced" in lines
    kept = read_results_csv(table)
    assert kept[0].name == "elsewhere/sac-seed0" and len(kept) == 5
    assert _rows(table)[1:] == _rows(local_grid / "results.csv")  # the grid's rows, as its own table has them
    run_grid(expand_grid(_grid()), local_grid, executor=pool, progress=False, echo=lines.append, results_csv=table)
    assert lines[-2] == f"{table}: 0 runs added, 4 replaced" and len(read_results_csv(table)) == 5


def test_a_folder_holding_other_settings_is_refused_not_overwritten(local_grid: Path, pool: Any) -> None:
    changed = _grid(seeds=[0], sweep={"horizon": [1]}, eval_episodes=4)
    outcome = run_grid(expand_grid(changed), local_grid, executor=pool, progress=False, echo=lambda _m: None)
    [(name, error)] = outcome.failed.items()
    assert name == "test_bench_run-CoinEnv/r2-horizon1-seed0"
    assert "other settings (['eval_episodes']" in error
    # the refused run's folder is untouched; restore the index for the other tests
    run_grid(expand_grid(_grid()), local_grid, executor=pool, progress=False, echo=lambda _m: None)


# In the default suite: about 13 s on 2 idle cores, 30-60 s on loaded ones (Ray starts in ~10 s
# and each worker imports torch and SB3). Skipped only when Ray cannot start a local instance.
def test_ray_gives_the_same_results_as_the_local_pool(local_grid: Path, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    out = tmp_path / "ray"
    try:
        outcome = run_grid(expand_grid(_grid()), out, executor="ray", jobs=2, progress=False, echo=lambda _m: None)
    except InvalidParameterError as exc:  # pragma: no cover - depends on the machine
        if "cannot start or join Ray" not in str(exc):
            raise
        if ray.is_initialized():
            ray.shutdown()
        pytest.skip(f"Ray could not start a local instance here: {exc}")
    assert outcome.exit_code == 0 and len(outcome.done) == 4
    assert _rows(out / "results.csv") == _rows(local_grid / "results.csv")


def test_a_crashing_run_is_retried_once_then_reported_and_the_rest_finishes(tmp_path: Path, pool: Any) -> None:
    marker = tmp_path / "flaky-crashed"
    grid = _grid(seeds=[0])
    grid.pop("sweep")
    # evaluations see at most 2 episodes × 8 steps, so only the training env crashes
    grid["tasks"] = {TASK: {"env.crash_after": 30, "env.marker": str(marker)}}  # r2: crashes once, then resumes
    grid["methods"] = {"r2": {}, "sac": {"env.crash_after": 17, "env.marker": None}}  # sac: crashes every time
    lines: list[str] = []
    outcome = run_grid(expand_grid(grid), tmp_path / "out", executor=pool, progress=False, echo=lines.append)
    assert outcome.exit_code == 1
    assert outcome.done == ["test_bench_run-CoinEnv/r2-seed0"]
    [(name, error)] = outcome.failed.items()
    assert name == "test_bench_run-CoinEnv/sac-seed0" and error == "RuntimeError: boom: the env broke"
    assert any(line.startswith("FAILED test_bench_run-CoinEnv/sac-seed0: RuntimeError") for line in lines)
    status = json.loads((tmp_path / "out" / "bench-status.json").read_text())
    assert status[name]["attempts"] == 2 and "Traceback" in status[name]["traceback"]
    assert status["test_bench_run-CoinEnv/r2-seed0"]["attempts"] == 2  # crashed once, then resumed
    assert marker.exists()
    summary = json.loads((tmp_path / "out" / "test_bench_run-CoinEnv/r2-seed0/summary.json").read_text())
    assert summary["complete"] and summary["sessions"] == 2  # resumed from its checkpoint at step 20


def _default_sigint() -> None:
    # a suite started in the background (`make test &`) runs with SIGINT ignored, and a child inherits that:
    # the driver must get Ctrl-C's default disposition back for the test to mean anything
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_mid_grid_stops_cleanly_and_a_rerun_resumes_without_repeating_finished_runs(
    tmp_path: Path, pool: Any
) -> None:
    import yaml

    grid = _grid(steps=240, eval_every=120, checkpoint_every=40)
    grid.pop("sweep")
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    out = tmp_path / "out"
    first, second = out / "test_bench_run-CoinEnv/r2-seed0", out / "test_bench_run-CoinEnv/r2-seed1"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), str(ROOT)]))
    cmd = [sys.executable, "-m", "r2wrap.cli.main", "bench", "run", str(path), "--jobs", "1", "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--no-progress"], env=env, cwd=tmp_path, start_new_session=True, preexec_fn=_default_sigint
    )
    # start_new_session: the driver leads its own group, so the signal reaches it and its workers only
    deadline = time.time() + 120
    try:
        while not ((first / "summary.json").exists() and (second / "checkpoints" / "LATEST").exists()):
            assert proc.poll() is None, "the grid ended before it could be killed"
            assert time.time() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends: the whole process group
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not (second / "summary.json").exists()
    status = json.loads((out / "bench-status.json").read_text())
    assert status[second.relative_to(out).as_posix()]["state"] == "interrupted"
    kept = (first / "summary.json").stat().st_mtime_ns
    outcome = run_grid(expand_grid(grid), out, executor=pool, progress=False, echo=lambda _m: None)
    assert outcome.skipped == [first.relative_to(out).as_posix()]
    assert outcome.done == [second.relative_to(out).as_posix()]
    assert (first / "summary.json").stat().st_mtime_ns == kept
    summary = json.loads((second / "summary.json").read_text())
    assert summary["complete"] and summary["sessions"] == 2 and summary["num_timesteps"] == 240
    assert "resumed" in (second / "bench.log").read_text()
    assert [r["step"] for r in _rows(second / "curve.csv")] == ["0", "120", "240"]
