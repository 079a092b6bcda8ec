"""``r2wrap check``: prints check_env's report; exit 0 when ready, 1 on errors, 2 on an unknown target."""

from __future__ import annotations

from typing import Any

import pytest

from r2wrap import RewardRelabelWrapper
from r2wrap.cli.check import env_factory
from r2wrap.cli.main import main
from r2wrap.testing import TaggedEnv


def ready_env() -> Any:
    """An entry point for the test: a tagged env in R² form."""
    return RewardRelabelWrapper(TaggedEnv(success_at=[3, None], max_episode_steps=5))


def test_ready_entry_point_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", f"{__name__}:ready_env", "--episodes", "2"]) == 0
    assert "ready for R²" in capsys.readouterr().out


def test_broken_entry_point_exits_1_and_says_what_to_change(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "r2wrap.testing.envs:TaggedEnv"]) == 1
    out = capsys.readouterr().out
    assert "success-ends-episode" in out and "terminate_on_success=True" in out


def test_gymnasium_id_without_success_signal(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "CartPole-v1", "--episodes", "1"]) == 1
    assert "success-signal" in capsys.readouterr().out


def test_strict_fails_on_warnings(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", f"{__name__}:never_succeeds", "--episodes", "1"]) == 0
    assert main(["check", f"{__name__}:never_succeeds", "--episodes", "1", "--strict"]) == 1
    assert "success-seen" in capsys.readouterr().out


def never_succeeds() -> Any:
    return RewardRelabelWrapper(TaggedEnv(success_at=None, max_episode_steps=3))


@pytest.mark.parametrize(
    ("target", "says"),
    [
        ("NoSuchEnv-v9", "neither an r2wrap task"),
        ("no_such_module_r2:Env", "cannot import module 'no_such_module_r2'"),
        ("r2wrap.testing.envs:NoSuchThing", "has no class or function 'NoSuchThing'"),
    ],
)
def test_unknown_target_exits_2(target: str, says: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", target]) == 2
    assert says in capsys.readouterr().err


def test_task_name_resolves_to_make_env() -> None:
    pytest.importorskip("r2wrap.tasks")
    factory = env_factory("metaworld/reach-v3")
    assert callable(factory)


def test_metaworld_task_is_ready() -> None:
    pytest.importorskip("metaworld")
    assert main(["check", "metaworld/reach-v3", "--episodes", "2"]) == 0


def test_metaworld_task_with_its_expert_checks_the_success_rules(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("metaworld")
    assert main(["check", "metaworld/reach-v3", "--episodes", "1", "--expert", "--strict"]) == 0
    assert "0 error(s), 0 warning(s)" in capsys.readouterr().out
