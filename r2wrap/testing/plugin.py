"""The r2wrap pytest plugin (registered through the ``pytest11`` entry point).

Installed with r2wrap, it gives every test session these fixtures:

Fixtures:
    r2_tagged_env: a factory ``r2_tagged_env(success_at=3, *, r2=True, **kwargs)`` of
        :class:`~r2wrap.testing.envs.TaggedEnv`, wrapped in
        :class:`~r2wrap.RewardRelabelWrapper` (R² form) unless ``r2=False``; closed after the test.
    r2_tagged_vec_env: a factory ``r2_tagged_vec_env(n_envs=2, success_at=3, **kwargs)`` of vector
        envs of tagged envs (see :func:`~r2wrap.testing.envs.make_tagged_vec_env`; SB3's
        ``DummyVecEnv`` by default, ``backend="gymnasium"`` for ``SyncVectorEnv``); closed after the test.
    r2_minari_path: a temporary ``MINARI_DATASETS_PATH`` for the test, restored afterwards.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from r2wrap.testing.envs import SuccessPattern, TaggedEnv, make_tagged_vec_env


@pytest.fixture
def r2_minari_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Point ``MINARI_DATASETS_PATH`` at a fresh temporary folder for one test."""
    path = tmp_path / "minari-datasets"
    path.mkdir()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(path))
    yield path


@pytest.fixture
def r2_tagged_env() -> Iterator[Callable[..., Any]]:
    """A factory of tagged envs in R² form: ``r2_tagged_env(success_at=3, *, r2=True, **kwargs)``."""
    made: list[Any] = []

    def make(success_at: SuccessPattern = 3, *, r2: bool = True, success_reward: float = 100.0, **kwargs: Any) -> Any:
        env: Any = TaggedEnv(success_at=success_at, **kwargs)
        if r2:
            from r2wrap.wrapper import RewardRelabelWrapper

            env = RewardRelabelWrapper(env, success_reward=success_reward, terminate_on_success=True)
        made.append(env)
        return env

    yield make
    for env in made:
        env.close()


@pytest.fixture
def r2_tagged_vec_env() -> Iterator[Callable[..., Any]]:
    """A factory of vector envs of tagged envs: ``r2_tagged_vec_env(n_envs=2, success_at=3, **kwargs)``."""
    made: list[Any] = []

    def make(n_envs: int = 2, success_at: SuccessPattern = 3, **kwargs: Any) -> Any:
        venv = make_tagged_vec_env(n_envs, success_at, **kwargs)
        made.append(venv)
        return venv

    yield make
    for venv in made:
        venv.close()
