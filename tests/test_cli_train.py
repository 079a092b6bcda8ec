"""``r2wrap train`` end to end on tiny budgets, and its one-line errors."""

from __future__ import annotations

import csv
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from r2wrap.cli.main import main

TINY = [
    "--set",
    "learning_starts=50",
    "--set",
    "net_arch=[8,8]",
    "--set",
    "batch_size=16",
    "--set",
    "buffer_size=1000",
    "--no-progress",
]
TAGGED = ["r2wrap.testing.envs:TaggedEnv", "--env-option", "success_at=[3,null]"]


def _train(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["train", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _rows(path: Path) -> list[dict[str, Any]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def test_tiny_run_writes_the_whole_run_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    code, out, _ = _train(
        [
            *TAGGED,
            "--method",
            "sac",
            "--steps",
            "240",
            "--eval-every",
            "100",
            "--eval-episodes",
            "4",
            "--checkpoint-every",
            "100",
            "--run-dir",
            str(run),
            *TINY,
        ],
        capsys,
    )
    assert code == 0
    assert f"run folder:  {run}" in out and "final success rate: 0.50 (2/4 episodes" in out
    rows = _rows(run / "curve.csv")
    assert [r["step"] for r in rows] == ["0", "100", "200", "240"]
    assert {r["episodes"] for r in rows} == {"4"} and {r["success_rate"] for r in rows} == {"0.5"}
    assert (run / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["final_success_rate"] == 0.5 and summary["complete"] and summary["evaluations"] == 4
    assert summary["method"] == "sac" and summary["num_timesteps"] == 240
    config = (run / "config.yaml").read_text()
    assert "resolved_hyper:" in config and "learning_starts: 50" in config and "gamma: 0.95" in config
    assert list((run / "tensorboard").rglob("events.out.tfevents.*"))
    assert (run / "model.zip").is_file()
    assert (run / "checkpoints" / "LATEST").read_text().strip() == "step-000000240"


def test_metaworld_r2_with_the_shipped_demos(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("metaworld")
    run = tmp_path / "mw"
    code, out, _ = _train(
        [
            "metaworld/reach-v3",
            "--method",
            "r2",
            "--demos",
            "r2wrap/metaworld-reach-v3/expert-v0",
            "--steps",
            "200",
            "--eval-every",
            "200",
            "--eval-episodes",
            "2",
            "--run-dir",
            str(run),
            "--set",
            "learning_starts=100",
            "--set",
            "net_arch=[16,16]",
            "--set",
            "buffer_size=20000",
            "--no-progress",
        ],
        capsys,
    )
    assert code == 0 and "final success rate" in out
    rows = _rows(run / "curve.csv")
    assert [r["step"] for r in rows] == ["0", "200"]
    assert float(rows[0]["bonus"]) == pytest.approx(17.1, abs=0.01)  # b at the bound for R=100, L=5, γ=0.95
    assert rows[0]["zeta"] == "0.0"


def test_recipe_settings_are_recorded_and_the_demos_survive_a_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--set demo_fraction/critic_layer_norm/n_critics/gradient_steps/learning_rate reach config.yaml;
    a resumed r2 run gets its demo store back from the checkpoint."""
    pytest.importorskip("metaworld")
    import pickle

    import yaml

    run = tmp_path / "mw"
    recipe = ["demo_fraction=0.25", "critic_layer_norm=true", "n_critics=3", "gradient_steps=2", "learning_rate=5e-3"]
    argv = ["metaworld/reach-v3", "--method", "r2", "--demos", "r2wrap/metaworld-reach-v3/expert-v0",
            "--steps", "120", "--eval-every", "120", "--eval-episodes", "1", "--checkpoint-every", "60",
            "--run-dir", str(run), "--set", "learning_starts=50", "--set", "net_arch=[8]",
            "--set", "buffer_size=100", "--no-progress"]  # fmt: skip
    for text in recipe:
        argv += ["--set", text]
    assert _train(argv, capsys)[0] == 0
    resolved = yaml.safe_load((run / "config.yaml").read_text())["resolved_hyper"]
    assert (resolved["demo_fraction"], resolved["critic_layer_norm"], resolved["n_critics"]) == (0.25, True, 3)
    assert (resolved["gradient_steps"], resolved["learning_rate"]) == (2, 5e-3)
    with open(run / "checkpoints" / "step-000000120" / "replay_buffer.pkl", "rb") as f:
        buf = pickle.load(f)
    from r2wrap.datasets import load

    total = load("r2wrap/metaworld-reach-v3/expert-v0").total_steps
    assert buf.demo_fraction == 0.25 and buf.demo_size() == total > 100  # every demo kept apart
    assert buf.full and buf.size() == 100  # the online ring (100 rows) wrapped; the demos did not age out
    code, out, _ = _train(["--resume", str(run), "--steps", "180", "--no-progress"], capsys)
    assert code == 0 and "resumed" in out
    with open(run / "checkpoints" / "step-000000180" / "replay_buffer.pkl", "rb") as f:
        again = pickle.load(f)
    np.testing.assert_array_equal(again.demo_buffer.observations, buf.demo_buffer.observations)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["metaworld/reech-v3"], "unknown task 'metaworld/reech-v3'; closest: metaworld/reach-v3"),
        (["nosuchmodule:Env"], "cannot load the env entry point 'nosuchmodule:Env'"),
        (["metaworld/reach-v3", "--method", "ddpg"], "unknown method 'ddpg'; valid: sac, demo, fd, bc, sail, r2"),
        (["metaworld/reach-v3", "--demos", "r2wrap/nope/expert-v0"], "unknown dataset 'r2wrap/nope/expert-v0'; valid:"),
        (["metaworld/reach-v3", "--eval-episodes", "0"], "`eval_episodes` should be an integer >= 1. Received 0"),
        (
            ["metaworld/reach-v3", "--set", "lerning_rate=1"],
            "`--set lerning_rate`: unknown key for method 'r2'; did you mean 'learning_rate'?",
        ),
        (["metaworld/reach-v3", "--set", "stpes"], "`--set` should be KEY=VALUE"),
        (
            ["metaworld/reach-v3", "--set", "demo_fraction=2"],
            "`demo_fraction` should be a number in [0, 1]. Received 2",
        ),
        (["metaworld/reach-v3", "--method", "sac", "--set", "n_critics=0"], "`n_critics` should be an integer >= 1"),
        ([], "name a TASK"),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(
    argv: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _train([*argv, "--steps", "10", "--no-progress"], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and expected in err, err
    assert not (tmp_path / "runs").exists()


def test_unwritable_run_dir_fails_before_training(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code, _, err = _train([*TAGGED, "--method", "sac", "--run-dir", str(blocker / "run"), *TINY], capsys)
    assert code == 2 and "is not writable" in err and "--run-dir" in err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        code, _, err = _train([*TAGGED, "--method", "sac", "--run-dir", str(ro / "run"), *TINY], capsys)
        assert code == 2 and "is not writable" in err


def test_full_disk_fails_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from r2wrap.training import run as run_module

    real = shutil.disk_usage
    monkeypatch.setattr(run_module.shutil, "disk_usage", lambda p: real(p)._replace(free=5 * 2**20))
    import stable_baselines3

    def no_training(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("training started")

    monkeypatch.setattr(stable_baselines3.SAC, "learn", no_training)
    code, _, err = _train(
        [
            *TAGGED,
            "--method",
            "sac",
            "--run-dir",
            str(tmp_path / "run"),
            "--set",
            "buffer_size=1000000",
            "--no-progress",
        ],
        capsys,
    )
    assert code == 2 and "not enough free space" in err and "5 MiB free" in err
    assert not (tmp_path / "run").exists()


def test_resume_refuses_changed_settings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    args = [*TAGGED, "--method", "sac", "--steps", "60", "--eval-every", "30", "--eval-episodes", "2"]
    assert _train([*args, "--run-dir", str(run), *TINY], capsys)[0] == 0
    code, _, err = _train(["--resume", str(run), "--method", "r2"], capsys)
    assert code == 2 and "cannot change: ['method']" in err
    code, _, err = _train(["--resume", str(run), "--set", "gamma=0.9"], capsys)
    assert code == 2 and "drop --config/--set" in err
    # extending a finished run: same layout as if it had been asked for from the start
    code, out, _ = _train(["--resume", str(run), "--steps", "90", "--no-progress"], capsys)
    assert code == 0 and "resumed" in out
    assert [r["step"] for r in _rows(run / "curve.csv")] == ["0", "30", "60", "90"]
    assert json.loads((run / "summary.json").read_text())["sessions"] == 2


def test_ctrl_c_says_how_to_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import stable_baselines3

    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(stable_baselines3.SAC, "learn", interrupted)
    code, _, err = _train([*TAGGED, "--method", "sac", "--run-dir", str(tmp_path / "run"), *TINY], capsys)
    assert code == 130 and f"r2wrap train --resume {tmp_path / 'run'}" in err


def test_curve_records_the_training_episodes_success(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``train_success``: SB3's success over the last 100 training episodes, for every method (here the
    TaggedEnv's episodes alternate: a success at step 3, then a failure cut at the time limit)."""
    from r2wrap.testing.envs import TaggedEnv

    run = tmp_path / "run"
    argv = [*TAGGED, "--method", "sac", "--steps", "200", "--eval-every", "100", "--eval-episodes", "2"]
    code, _, _ = _train([*argv, "--run-dir", str(run), *TINY], capsys)
    assert code == 0
    limit = TaggedEnv(success_at=[3, None]).max_episode_steps
    ends = np.cumsum([3, limit] * 200)  # the step at which each training episode ends
    rows = _rows(run / "curve.csv")
    assert rows[0]["train_success"] == ""  # no training episode has ended at step 0
    for r in rows[1:]:
        k = int((ends <= int(r["step"])).sum())
        assert float(r["train_success"]) == pytest.approx(((k + 1) // 2) / k), r
