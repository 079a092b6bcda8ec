"""Expert versions: reach-v3's fingers-aimed expert (version 1) and the datasets it records."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("metaworld")

from r2wrap.datasets import build_dataset, dataset_id, dataset_version, load
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks import EXPERT_VERSIONS, for_task
from r2wrap.tasks.metaworld.experts import Expert, FingersReachPolicy
from tests._scripts import load_script


def test_the_fingers_aimed_expert_is_metaworlds_reach_policy_aimed_4_5_cm_higher() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = rng.uniform(-0.5, 0.5, size=39)
        hand, goal = obs[0:3], obs[36:39]
        want = np.clip(5.0 * (goal + np.array([0.0, 0.0, 0.045]) - hand), -1, 1)
        np.testing.assert_allclose(FingersReachPolicy().get_action(obs), [*want, 0.0])
    assert isinstance(Expert("reach-v3", version=1).policy, FingersReachPolicy)
    assert type(Expert("reach-v3").policy).__name__ == "SawyerReachV3Policy"


def test_a_small_vertical_bias_breaks_metaworlds_reach_expert_and_not_the_fingers_aimed_one() -> None:
    # Meta-World's policy rests with the hand at the goal: the fingers' centre, 4.5 cm lower, is 5 mm
    # inside the 5 cm success sphere. A bias of 5 % of the action range leaves it outside on most
    # episodes; the fingers-aimed expert rests at the sphere's centre and keeps succeeding.
    measure = load_script("studies/expert-margin/expert_margin.py").measure

    def success(version: int, bias: float) -> float:
        return float(measure(version, bias, axis=2, episodes=20, seed=1_000_000)[0])

    assert success(0, 0.0) == 1.0 and success(1, 0.0) == 1.0
    assert success(0, -0.05) <= 0.3
    assert success(1, -0.05) == 1.0 and success(1, -0.2) == 1.0


def test_the_margin_is_measured_on_any_metaworld_task() -> None:
    # coffee-push's scripted expert pushes the mug and does not rest at an edge: a vertical bias of
    # -0.2 leaves it succeeding (studies/expert-margin/expert-margin-coffee-push-v3.md: 1.00 over 50 episodes).
    measure = load_script("studies/expert-margin/expert_margin.py").measure
    success, length = measure(0, -0.2, axis=2, episodes=3, seed=1_000_000, task="metaworld/coffee-push-v3")
    assert success == 1.0 and length < 150


def test_versions_a_task_lacks_are_refused_with_the_valid_ones() -> None:
    assert set(EXPERT_VERSIONS) == {"metaworld/reach-v3"}
    with pytest.raises(InvalidParameterError, match="no expert version 1; valid: 0"):
        Expert("button-press-v3", version=1)
    with pytest.raises(InvalidParameterError, match="no expert version 2; valid: 0, 1"):
        for_task("reach-v3", version=2)
    with pytest.raises(InvalidParameterError, match="no expert version 1; valid: 0"):
        for_task("pybullet/reach-target-v0", version=1)
    with pytest.raises(InvalidParameterError, match="no expert version 1"):
        build_dataset("button-press-v3", episodes=1, version=1, out="unused", progress=False)


def test_the_version_is_in_the_id_and_the_shipped_v1_dataset_is_the_fingers_experts() -> None:
    assert dataset_id("reach-v3", version=1) == "r2wrap/metaworld-reach-v3/expert-v1"
    assert dataset_version("r2wrap/metaworld-reach-v3/expert-v1") == 1
    assert dataset_version("r2wrap/metaworld-reach-v3/expert-noise0p1-v0") == 0
    ds = load("r2wrap/metaworld-reach-v3/expert-v1")
    meta = ds.storage.metadata
    assert meta["expert_version"] == 1 and meta["expert_success_rate"] == 1.0
    assert "FingersReachPolicy" in meta["algorithm_name"]
    v0 = load("r2wrap/metaworld-reach-v3/expert-v0")
    assert "expert_version" not in v0.storage.metadata  # version 0's bytes are what they were
    assert ds.total_steps < v0.total_steps  # the same 100 goals (seed 0), reached sooner


def test_a_relative_out_folder_works(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.chdir(tmp_path)
    ds = build_dataset("reach-v3", episodes=2, version=1, out="rel", progress=False)
    assert ds.total_episodes == 2 and (tmp_path / "rel" / "r2wrap" / "metaworld-reach-v3" / "expert-v1").is_dir()
