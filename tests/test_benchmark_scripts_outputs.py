"""The benchmark, study and dataset scripts do what their flags say: tracked result files are written
only with ``--write``, a run with other settings is trained rather than read back, and a long
measurement prints progress."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pytest

from tests._scripts import load_benchmark, load_script


def _fake_run(calls: list[tuple[str, int, int]]) -> Any:
    def run(method: str, seed: int, steps: int, eval_every: int, eval_episodes: int, root: Path) -> Path:
        calls.append((method, seed, steps))
        out = root / f"{method}-seed{seed}"
        out.mkdir(parents=True, exist_ok=True)
        (out / "curve.csv").write_text("step,success_rate\n0,0.0\n")
        summary = {"seed": seed, "steps": steps, "eval_every": eval_every, "eval_episodes": eval_episodes}
        (out / "summary.json").write_text(json.dumps(summary))
        return out

    return run


def test_fetch_her_trains_a_short_run_instead_of_reprinting_the_committed_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fetch = load_script("studies/fetch-her/fetch_her.py")
    committed = {p: p.stat().st_mtime_ns for p in fetch.RESULTS.rglob("*") if p.is_file()}
    calls: list[tuple[str, int, int]] = []
    monkeypatch.setattr(fetch, "run", _fake_run(calls))
    monkeypatch.setattr(fetch, "report", lambda root: f"report of {root}")
    out = tmp_path / "fetch"
    assert fetch.main(["--seeds", "0", "--steps", "1000", "--out", str(out)]) == 0
    assert calls == [("her", 0, 1000), ("her-r2", 0, 1000)]
    assert (out / "her-seed0" / "summary.json").is_file()
    # the same settings again: kept; other steps: trained again
    assert fetch.main(["--seeds", "0", "--steps", "1000", "--out", str(out)]) == 0
    assert len(calls) == 2
    assert fetch.main(["--seeds", "0", "--steps", "2000", "--out", str(out), "--methods", "her"]) == 0
    assert calls[-1] == ("her", 0, 2000)
    # the committed results were neither read as these runs nor rewritten
    assert {p: p.stat().st_mtime_ns for p in fetch.RESULTS.rglob("*") if p.is_file()} == committed
    with pytest.raises(SystemExit):  # writing there takes --write
        fetch.main(["--report", "--out", str(fetch.RESULTS)])


def test_fetch_her_keeps_the_committed_runs_of_its_default_settings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import shutil

    fetch = load_script("studies/fetch-her/fetch_her.py")
    monkeypatch.setattr(fetch, "RESULTS", shutil.copytree(fetch.RESULTS, tmp_path / "committed"))
    calls: list[tuple[str, int, int]] = []
    monkeypatch.setattr(fetch, "run", _fake_run(calls))
    monkeypatch.setattr(fetch, "report", lambda root: f"report of {root}")
    assert fetch.main(["--write", "--seeds", "0,1,2"]) == 0
    assert calls == []  # 20k steps, 50 episodes every 2500: the committed runs are those


def test_robotics_experts_writes_the_committed_json_only_with_write(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    experts = load_script("datasets/robotics_experts.py")
    row = {"task": "robotics/FetchReach-v4", "episodes": 1, "successes": 1, "success_rate": 1.0}
    row |= {"wilson_95": [0.2, 1.0], "mean_length_of_successes": 3.0, "steps_per_s": 100.0}
    monkeypatch.setattr(experts, "measure", lambda task, episodes: dict(row, task=task))
    monkeypatch.setattr(experts, "import_suite_quietly", lambda task: None)
    out = tmp_path / "robotics_experts.json"
    monkeypatch.setattr(experts, "OUT", out)
    monkeypatch.setattr(sys, "argv", ["robotics_experts.py", "--episodes", "1", "--tasks", "robotics/FetchReach-v4"])
    assert experts.main() == 0
    assert not out.exists() and "| `robotics/FetchReach-v4` | 1.00 (1/1)" in capsys.readouterr().out
    monkeypatch.setattr(sys, "argv", [*sys.argv, "--write"])
    assert experts.main() == 0
    assert json.loads(out.read_text())[0]["task"] == "robotics/FetchReach-v4"


def test_overhead_prints_a_progress_line_each_round(capsys: pytest.CaptureFixture[str]) -> None:
    overhead = load_benchmark("overhead")
    overhead.alternate(lambda: 1.0, lambda: 2.0, rounds=3, label="a measure")
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and err[-1].endswith("a measure: round 3/3, ratio 2.000")
