"""``r2wrap train``/``compare``: every typed name gets the closest match, and every refusal comes before a
run folder is made (one line on stderr, exit 2, nothing under runs/, no "run folder:" printed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from r2wrap.cli.main import main
from r2wrap.testing.envs import TaggedEnv

TINY = ["--set", "learning_starts=20", "--set", "net_arch=[8]", "--set", "batch_size=8", "--set", "buffer_size=200"]


def solved_key_env() -> gym.Env[Any, Any]:
    """A user's env that reports success as info["solved"] (neither "success" nor "is_success")."""
    return TaggedEnv(success_at=[3, None], max_episode_steps=5, success_key="solved", terminate_on_success=True)


class DiscreteEnv(gym.Env[np.ndarray, int]):
    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(2, np.float32), {"is_success": False}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.zeros(2, np.float32), 0.0, False, True, {"is_success": False}


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["metaworld/reach-v3", "--method", "stri2"], "unknown method 'stri2'; did you mean 'stir2'?"),
        (["metaworld/reach-v3", "--method", "SAC-demo"], "did you mean 'demo'?"),
        (["metaworld/reech-v3"], "unknown task 'metaworld/reech-v3'; closest: metaworld/reach-v3"),
        (
            ["metaworld/reach-v3", "--set", "learning_rat=3e-4"],
            "`--set learning_rat`: unknown key for method 'r2'; did you mean 'learning_rate'?",
        ),
        (["metaworld/reach-v3", "--set", "eval_evry=100"], "did you mean 'eval_every'?"),
        (["metaworld/reach-v3", "--recipe", "papr"], "did you mean 'paper'?"),
        (
            ["metaworld/button-press-v3", "--method", "demo"],
            "method 'demo' needs demonstrations: set `demos` (--demos) to a dataset id, e.g. the task's shipped "
            "expert dataset: `--demos r2wrap/metaworld-button-press-v3/expert-v0`",
        ),
        (
            ["metaworld/reach-v3", "--demos", "r2wrap/metaworld-reach-v3/expert-v9"],
            "closest: r2wrap/metaworld-reach-v3",
        ),
        (["CartPole-v1", "--method", "sac"], "task 'CartPole-v1' has a Discrete(2) action space"),
        ([f"{__name__}:DiscreteEnv", "--method", "sac"], "need a continuous one (gymnasium.spaces.Box)"),
        (
            ["Pendulum-v1", "--method", "sac"],
            "task 'Pendulum-v1' reports no success: its info has keys []; add `--success-key KEY`",
        ),
        ([f"{__name__}:solved_key_env", "--method", "sac"], "its info has keys ['solved']; add `--success-key KEY`"),
        (["metaworld/reach-v3", "--success-key", "solved"], "reports its own success"),
    ],
)
def test_refused_before_any_run_folder_with_the_closest_name(
    argv: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code = main(["train", *argv, "--steps", "10", "--no-progress"])
    out = capsys.readouterr()
    assert code == 2 and len(out.err.strip().splitlines()) == 1 and expected in out.err, out.err
    assert "run folder" not in out.out
    assert not (tmp_path / "runs").exists()


def test_method_names_are_matched_in_any_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    argv = ["train", f"{__name__}:solved_key_env", "--success-key", "solved", "--method", "SAC", "--steps", "30"]
    assert (
        main([*argv, "--eval-every", "30", "--eval-episodes", "2", "--run-dir", str(run), "--no-progress", *TINY]) == 0
    )
    out = capsys.readouterr().out
    # --success-key reaches the wrapper: the episodes that reach step 3 succeed
    assert "final success rate: 0.50 (1/2 episodes" in out
    import yaml

    options = yaml.safe_load((run / "config.yaml").read_text())["options"]
    assert options["method"] == "sac" and options["env_options"] == {"wrapper.success_key": "solved"}


def test_compare_matches_method_names_in_any_case_and_checks_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cmp"
    code = main(["compare", "CartPole-v1", "--methods", "SAC,R2", "--seeds", "0", "--steps", "10", "--out", str(out)])
    assert code == 2 and "Discrete(2) action space" in capsys.readouterr().err
    assert not out.exists()
    code = main(["compare", "metaworld/reach-v3", "--methods", "sac,stri2", "--seeds", "0", "--out", str(out)])
    assert code == 2 and "did you mean 'stir2'?" in capsys.readouterr().err


def test_check_suggests_the_closest_task(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "metaworld/reech-v3"]) == 2
    assert "did you mean 'metaworld/reach-v3'?" in capsys.readouterr().err
