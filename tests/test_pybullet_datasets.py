"""The shipped PyBullet datasets: they load, match the env, replay exactly, and rebuild byte for byte (slow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from r2wrap import RewardRelabelWrapper
from r2wrap.datasets import build_dataset, check_spaces, dataset_id, load, parse_dataset_id
from r2wrap.datasets.location import REPO_DATASETS
from r2wrap.tasks import PYBULLET, episode_limit, make_env

pytest.importorskip("minari")
pytest.importorskip("pybullet")

IDS = [f"r2wrap/pybullet-{name}/expert-v0" for name in PYBULLET.names]


def test_ids_follow_the_scheme() -> None:
    assert [dataset_id(task) for task in PYBULLET.tasks] == IDS
    assert [parse_dataset_id(i) for i in IDS] == [(task, 0.0) for task in PYBULLET.tasks]


@pytest.mark.parametrize("ds_id", IDS)
def test_dataset_loads_matches_env_and_replays(ds_id: str) -> None:
    ds = load(ds_id)
    task = parse_dataset_id(ds_id)[0]
    meta = ds.storage.metadata
    assert ds.total_episodes == 100 and meta["seed"] == 0 and meta["task"] == task
    assert meta["episode_limit"] == episode_limit(task) and meta["expert_success_rate"] >= 0.95
    env = ds.recover_environment()
    assert isinstance(env, RewardRelabelWrapper) and env.spec.id == f"r2wrap/PyBullet-{task.split('/')[1]}"
    check_spaces(ds, env)
    check_spaces(ds, make_env(task, gamma=0.99))
    for index in (0, 99):
        ep = ds[index]
        seed = next(iter(ds.storage.get_episode_metadata([index])))["seed"]
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(obs, ep.observations[0])
        for t, action in enumerate(ep.actions):
            obs, reward, terminated, truncated, _ = env.step(action)
            np.testing.assert_array_equal(obs, ep.observations[t + 1])
            assert reward == ep.rewards[t] and terminated == ep.terminations[t] and truncated == ep.truncations[t]
        assert ep.terminations[-1] and ep.rewards[-1] == 100.0 and (ep.rewards[:-1] == 0).all()


@pytest.mark.slow
@pytest.mark.parametrize("ds_id", IDS)
def test_rebuild_reproduces_the_shipped_bytes(tmp_path: Path, ds_id: str) -> None:
    # ~5-15 s a dataset on one core; `python datasets/build_all.py --check` does all eight.
    from r2wrap.datasets.digest import file_sha256, read_checksums

    task, noise = parse_dataset_id(ds_id)
    build_dataset(task, episodes=100, seed=0, noise=noise, out=tmp_path, progress=False)
    sums = read_checksums(REPO_DATASETS)
    for name in ("main_data.hdf5", "metadata.json"):
        rel = f"{ds_id}/data/{name}"
        assert file_sha256(tmp_path / rel) == sums[rel], f"{rel} differs from SHA256SUMS"
