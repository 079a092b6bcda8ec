"""Minari datasets: round trip, determinism, recovery, R² labels against a slow loop, errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import BonusAboveBoundError, InvalidParameterError, RewardRelabelWrapper, SpaceMismatchError, max_bonus
from r2wrap.datasets import (
    SHIPPED,
    CorruptDatasetError,
    build_dataset,
    check_spaces,
    dataset_id,
    dataset_version,
    load,
    parse_dataset_id,
    to_transitions,
    verify,
)
from r2wrap.datasets.location import REPO_DATASETS

minari = pytest.importorskip("minari")
h5py = pytest.importorskip("h5py")
pytest.importorskip("metaworld")
pytestmark = pytest.mark.filterwarnings("ignore:Constant")

REACH = "r2wrap/metaworld-reach-v3/expert-v0"


def _tiny(root: Path | None = None, **kwargs: object) -> object:
    return build_dataset("metaworld/reach-v3", **{"episodes": 3, "seed": 0, "progress": False, "out": root, **kwargs})


def _reference_rewards(episodes: list, horizon: int, bonus: float, mode: str = "add") -> np.ndarray:
    """Slow and obvious: walk every step of every episode."""
    out = []
    for ep in episodes:
        success = bool(ep.infos["success"][-1])
        n = len(ep.rewards)
        for i, r in enumerate(ep.rewards):
            to_end = n - 1 - i
            if success and 1 <= to_end <= horizon:
                out.append(r + bonus if mode == "add" else bonus)
            else:
                out.append(float(r))
    return np.array(out)


def test_ids_round_trip() -> None:
    assert dataset_id("metaworld/reach-v3") == REACH
    assert parse_dataset_id(dataset_id("sweep-into-v3", noise=0.25)) == ("metaworld/sweep-into-v3", 0.25)
    with pytest.raises(InvalidParameterError, match="not an r2wrap dataset id"):
        parse_dataset_id("D4RL/door/human-v0")


def test_round_trip_with_minari(r2_minari_path: Path) -> None:
    _tiny()
    ds = minari.load_dataset(REACH)
    meta = ds.storage.metadata
    assert ds.total_episodes == 3 and meta["expert_success_rate"] == 1.0 and meta["success_reward"] == 100.0
    for key in ("author", "algorithm_name", "description", "code_permalink", "eval_env_spec"):
        assert meta[key]
    assert any(r.startswith("metaworld==3.1.1") for r in meta["requirements"])
    assert all("==" in r for r in meta["requirements"])
    for ep in ds.iterate_episodes():
        n = len(ep.rewards)
        assert ep.observations.shape == (n + 1, 39) and ep.observations.dtype == np.float32
        assert ep.actions.dtype == np.float32 and (np.abs(ep.actions) <= 1).all()
        assert ep.infos["success"].shape == (n + 1,) and ep.infos["success"][-1] and not ep.infos["success"][:-1].any()
        assert ep.terminations[-1] and ep.rewards[-1] == 100.0 and (ep.rewards[:-1] == 0).all()


def test_recover_environment_replays_an_episode(r2_minari_path: Path) -> None:
    ds = _tiny()
    env = ds.recover_environment()
    assert isinstance(env, RewardRelabelWrapper) and env.spec.id == "r2wrap/MetaWorld-reach-v3"
    check_spaces(ds, env)
    seed = next(iter(ds.storage.get_episode_metadata([1])))["seed"]
    ep = ds[1]
    obs, _ = env.reset(seed=seed)
    np.testing.assert_array_equal(obs, ep.observations[0])
    for t, action in enumerate(ep.actions):
        obs, reward, terminated, _, _ = env.step(action)
        np.testing.assert_array_equal(obs, ep.observations[t + 1])
        assert reward == ep.rewards[t] and terminated == ep.terminations[t]
    assert isinstance(ds.recover_environment(eval_env=True), RewardRelabelWrapper)


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    _tiny(tmp_path / "a")
    _tiny(tmp_path / "b")
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    assert any(f.name == "main_data.hdf5" for f in files)
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    assert (tmp_path / "a" / REACH).exists()


def test_noise_in_id_and_metadata(r2_minari_path: Path) -> None:
    ds = _tiny(episodes=1, noise=0.1)
    assert ds.storage.metadata["dataset_id"] == "r2wrap/metaworld-reach-v3/expert-noise0p1-v0"
    assert ds.storage.metadata["noise"] == 0.1


def test_keep_failed_and_too_few_successes(r2_minari_path: Path) -> None:
    ds = build_dataset("metaworld/reach-v3", episodes=2, noise=50.0, keep_failed=True, progress=False)
    meta = ds.storage.metadata
    assert meta["expert_attempts"] == 2 and meta["only_successful"] is False
    assert all(c.ok is not False for c in verify(meta["dataset_id"]))
    with pytest.raises(InvalidParameterError, match="succeeded 0 times in 2 attempts"):
        build_dataset("metaworld/reach-v3", episodes=2, max_attempts=2, noise=50.0, overwrite=True, progress=False)
    assert load(meta["dataset_id"]).total_episodes == 2  # a failed rebuild leaves the old dataset


def test_existing_dataset_needs_overwrite(r2_minari_path: Path) -> None:
    _tiny(episodes=1)
    with pytest.raises(InvalidParameterError, match="already exists"):
        _tiny(episodes=1)
    assert _tiny(episodes=2, overwrite=True).total_episodes == 2


@pytest.mark.parametrize("kwargs", [{"episodes": 0}, {"seed": -1}, {"noise": -0.5}, {"task": "metaworld/x-v3"}])
def test_build_rejects_bad_arguments(r2_minari_path: Path, kwargs: dict) -> None:
    args = {"task": "metaworld/reach-v3", "episodes": 1, "progress": False, **kwargs}
    with pytest.raises(InvalidParameterError):
        build_dataset(**args)


@pytest.mark.parametrize(
    ("horizon", "gamma", "mode"), [(5, 0.95, "add"), (5, None, "add"), (1, 0.99, "replace"), (200, None, "add")]
)
def test_to_transitions_matches_slow_loop(horizon: int, gamma: float | None, mode: str) -> None:
    ds = load(REACH)
    episodes = list(ds.iterate_episodes())
    t = to_transitions(ds, horizon=horizon, gamma=gamma, mode=mode)
    b = max_bonus(100.0, horizon, gamma)
    np.testing.assert_allclose(t.rewards, _reference_rewards(episodes, horizon, b, mode))
    np.testing.assert_array_equal(t.observations, np.concatenate([ep.observations[:-1] for ep in episodes]))
    np.testing.assert_array_equal(t.next_observations, np.concatenate([ep.observations[1:] for ep in episodes]))
    np.testing.assert_array_equal(t.actions, np.concatenate([ep.actions for ep in episodes]))
    np.testing.assert_array_equal(t.lengths, [len(ep.rewards) for ep in episodes])
    assert t.is_demo.all() and t.success.all() and (t.terminations == (t.steps_to_end == 0)).all()


def test_to_transitions_bonus_zero_failed_episodes_and_reward() -> None:
    def ep(rewards: list[float], success: bool) -> SimpleNamespace:
        n = len(rewards)
        return SimpleNamespace(
            observations=np.arange(n + 1, dtype=np.float32)[:, None],
            actions=np.zeros((n, 1), np.float32),
            rewards=np.array(rewards),
            terminations=np.array([False] * (n - 1) + [success]),
            truncations=np.array([False] * (n - 1) + [not success]),
            infos={"success": np.array([False] * n + [success])},
        )

    eps = [ep([0, 0, 0, 50], True), ep([0, 0, 0], False), ep([0, 50], True)]
    t = to_transitions(eps, horizon=2, success_reward=50.0)
    np.testing.assert_allclose(t.rewards, _reference_rewards(eps, 2, max_bonus(50.0, 2)))
    np.testing.assert_array_equal(t.rewards, [0, 25, 25, 50, 0, 0, 0, 25, 50])
    np.testing.assert_array_equal(t.success, [1, 1, 1, 1, 0, 0, 0, 1, 1])
    np.testing.assert_array_equal(to_transitions(eps, horizon=2, bonus=0).rewards, [0, 0, 0, 50, 0, 0, 0, 0, 50])
    with pytest.raises(BonusAboveBoundError):
        to_transitions(eps, horizon=2, bonus=30.0, success_reward=50.0)
    with pytest.raises(InvalidParameterError, match="no episodes"):
        to_transitions([])
    with pytest.raises(InvalidParameterError, match="MinariDataset or an iterable"):
        to_transitions(3)


def test_load_finds_shipped_without_and_with_minari_path(monkeypatch: pytest.MonkeyPatch, r2_minari_path: Path) -> None:
    assert load(REACH).total_episodes == 100  # MINARI_DATASETS_PATH set but empty: falls through to datasets/
    monkeypatch.delenv("MINARI_DATASETS_PATH")
    assert load(REACH).total_episodes == 100
    assert Path(load(REACH).storage.data_path).is_relative_to(REPO_DATASETS)


def test_minari_path_wins_over_shipped(r2_minari_path: Path) -> None:
    _tiny()
    ds = load(REACH)
    assert ds.total_episodes == 3 and Path(ds.storage.data_path).is_relative_to(r2_minari_path)


def test_unknown_id_lists_valid() -> None:
    with pytest.raises(InvalidParameterError, match=r"unknown dataset .*r2wrap/metaworld-reach-v3/expert-v0"):
        load("r2wrap/metaworld-reach-v3/expert-v9")


def test_space_mismatch_names_both_shapes() -> None:
    with pytest.raises(SpaceMismatchError, match=r"observation shape \(39,\) in the dataset, \(3,\) in the env"):
        check_spaces(load(REACH), gym.make("Pendulum-v1"))


def _copy(r2_minari_path: Path) -> Path:
    src = REPO_DATASETS / REACH
    dst = r2_minari_path / REACH
    shutil.copytree(src, dst)
    return dst / "data" / "main_data.hdf5"


def test_truncated_file_gives_clear_error(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    h5.write_bytes(h5.read_bytes()[: h5.stat().st_size // 2])
    with pytest.raises(CorruptDatasetError, match=str(h5)):
        to_transitions(load(REACH))


def test_overwritten_bytes_give_clear_error(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    data = bytearray(h5.read_bytes())
    data[: len(data) // 3 : 7] = b"\xff" * len(data[: len(data) // 3 : 7])
    h5.write_bytes(bytes(data))
    with pytest.raises(CorruptDatasetError, match="main_data.hdf5"):
        to_transitions(load(REACH))


def test_broken_metadata_gives_clear_error(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    (h5.parent / "metadata.json").write_text("{not json")
    with pytest.raises(CorruptDatasetError, match="metadata.json"):
        load(REACH)


@pytest.mark.parametrize("ds_id", SHIPPED)
def test_shipped_datasets_verify(ds_id: str) -> None:
    checks = verify(ds_id)
    assert [c for c in checks if c.ok is False] == []
    assert {c.name for c in checks if c.ok} >= {"sha256 main_data.hdf5", "content sha256", "spaces", "all successful"}
    meta = load(ds_id).storage.metadata
    assert meta["total_episodes"] == 100 and meta["seed"] == 0 and meta["dataset_size"] < 20


def test_verify_catches_edited_arrays(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    shutil.copy(REPO_DATASETS / "SHA256SUMS", r2_minari_path / "SHA256SUMS")
    with h5py.File(h5, "r+") as f:
        f["episode_0/actions"][0, 0] = 0.123
    failed = {c.name for c in verify(REACH) if c.ok is False}
    assert failed == {"sha256 main_data.hdf5", "content sha256"}


def test_verify_catches_false_success_claim(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    with h5py.File(h5, "r+") as f:
        f["episode_2/infos/success"][-1] = False
    failed = {c.name: c.detail for c in verify(REACH) if c.ok is False}
    assert "all successful" in failed and "episodes" in failed and "episode 2" in failed["episodes"]


def test_shipped_files_are_small() -> None:
    sizes = [p.stat().st_size for p in REPO_DATASETS.rglob("*") if p.is_file()]
    # nine datasets: five Meta-World (reach twice: expert-v0 and -v1) and four PyBullet (9.6 MB, mostly
    # HDF5 index for 100 episodes)
    assert max(sizes) < 20e6 and sum(sizes) < 30e6
    sums = (REPO_DATASETS / "SHA256SUMS").read_text().splitlines()
    assert len(sums) == 2 * len(SHIPPED)
    assert json.loads((REPO_DATASETS / REACH / "data" / "metadata.json").read_text())["episode_limit"] == 150


def _rebuild_matches_shipped(ds_id: str, root: Path) -> None:
    from r2wrap.datasets.digest import episode_differences
    from r2wrap.datasets.load import iter_episodes, open_checked

    task, noise = parse_dataset_id(ds_id)
    build_dataset(task, episodes=100, seed=0, noise=noise, version=dataset_version(ds_id), out=root, progress=False)
    # Same metadata but for the content digest, which covers the logged infos below (and so the HDF5
    # file's bytes differ with them).
    meta = [json.loads((base / ds_id / "data" / "metadata.json").read_text()) for base in (root, REPO_DATASETS)]
    for m in meta:
        m.pop("content_sha256")
    assert meta[0] == meta[1]
    # Same episodes: the arrays bit for bit, float infos (Meta-World's logged dense reward, whose last
    # bits depend on the CPU) to 1e-12. The HDF5 bytes and content_sha256 move with those bits.
    got, want = (list(iter_episodes(open_checked(base / ds_id))) for base in (root, REPO_DATASETS))
    assert len(want) == 100
    assert episode_differences(got, want) == []


def test_rebuild_reproduces_the_shipped_reach_episodes(tmp_path: Path) -> None:
    _rebuild_matches_shipped(REACH, tmp_path)


def test_rebuild_reproduces_the_fingers_aimed_reach_episodes(tmp_path: Path) -> None:
    _rebuild_matches_shipped("r2wrap/metaworld-reach-v3/expert-v1", tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("ds_id", SHIPPED[2:])
def test_rebuild_reproduces_every_shipped_dataset(tmp_path: Path, ds_id: str) -> None:
    _rebuild_matches_shipped(ds_id, tmp_path)


def test_import_without_minari_gives_install_hint() -> None:
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['minari'] = None; sys.modules['h5py'] = None\n"
        "import r2wrap.datasets as d\n"
        "try:\n    d.load('r2wrap/metaworld-reach-v3/expert-v0')\n"
        "except d.CorruptDatasetError:\n    raise\n"
        "except ImportError as e:\n    print('hint:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'pip install "r2wrap[minari]"' in out.stdout
