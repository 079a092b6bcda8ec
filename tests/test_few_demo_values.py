"""studies/few-demo-values/few_demo_values.py: the critics' value of the actor's actions beside the labels'."""

from __future__ import annotations

import doctest
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from tests._scripts import load_script


def test_doctests() -> None:
    result = doctest.testmod(load_script("studies/few-demo-values/few_demo_values.py"))
    assert result.attempted > 0 and result.failed == 0


def _episode(n: int, success: bool, reward: float = 100.0) -> SimpleNamespace:
    """A demo episode of n steps, ending in a success (reward R, terminated) or cut by the time limit."""
    rewards = np.zeros(n)
    rewards[-1] = reward if success else 0.0
    ends = np.zeros(n, dtype=bool)
    ends[-1] = True
    return SimpleNamespace(
        observations=np.zeros((n + 1, 2)),
        actions=np.zeros((n, 1)),
        rewards=rewards,
        terminations=ends if success else np.zeros(n, dtype=bool),
        truncations=np.zeros(n, dtype=bool) if success else ends,
    )


def test_labels_value_matches_a_loop_over_the_episodes() -> None:
    fdv = load_script("studies/few-demo-values/few_demo_values.py")
    shape, R, b, L, g = [(7, True), (2, True), (5, False), (4, True)], 100.0, 3.0, 2, 0.9
    returns = []
    for n, success in shape:
        rewards = [0.0] * n
        if success:  # a failed demo keeps its zeros: no R, no bonus
            rewards[-1] = R
            for t in range(max(0, n - 1 - L), n - 1):  # the L non-final steps before the success
                rewards[t] += b
        acc = 0.0
        for r in reversed(rewards):
            acc = r + g * acc
            returns.append(acc)
    episodes = [_episode(n, success) for n, success in shape]
    value = fdv.labels_value(episodes, success_reward=R, bonus=b, horizon=L, gamma=g)
    assert value == pytest.approx(np.mean(returns))
    # bonus 0: the episodes' own rewards (RLPD's labels)
    plain = [g ** (n - 1 - t) * R * success for n, success in shape for t in range(n)]
    assert fdv.labels_value(episodes, success_reward=R, bonus=0.0, horizon=L, gamma=g) == pytest.approx(np.mean(plain))


def _run(root: Path, method: str, hyper: dict[str, object], complete: bool) -> Path:
    from torch.utils.tensorboard import SummaryWriter

    run = root / "assembly-v3" / f"{method}-seed0"
    writer = SummaryWriter(str(run / "tensorboard" / "sb3_1"))
    for step in range(1000, 11000, 1000):  # the last 5000 steps: 6000..10000
        writer.add_scalar("train/actor_loss", -float(step) / 100, step)
        writer.add_scalar("train/ent_coef", 0.1, step)
        writer.add_scalar("rollout/success_rate", 0.0, step)
    writer.close()
    base = {"success_reward": 100.0, "horizon": 1, "gamma": 0.5, "bonus": 10.0, "demo_fraction": 0.5}
    options = {"method": method, "demos": "some/dataset", "demo_episodes": 2}
    (run / "config.yaml").write_text(yaml.safe_dump({"options": options, "resolved_hyper": {**base, **hyper}}))
    (run / "summary.json").write_text(json.dumps({"complete": complete}))
    return run


def test_a_row_per_run_with_the_labels_the_learner_trains_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fdv = load_script("studies/few-demo-values/few_demo_values.py")
    monkeypatch.setattr(fdv, "_demo_episodes", lambda dataset_id, episodes: [_episode(3, True)] * episodes)
    r2 = _run(tmp_path / "a", "r2", {}, complete=True)
    rlpd = _run(tmp_path / "b", "rlpd", {"r2_labels": False}, complete=False)
    stir2 = _run(tmp_path / "c", "stir2", {}, complete=True)
    out = tmp_path / "out.md"
    assert fdv.main([str(r2), str(rlpd), str(stir2), "--out", str(out)]) == 0
    rows = [line for line in out.read_text().splitlines() if line.startswith("| assembly")]
    # r2: rewards 0, 10, 100 under b = 10: returns 30, 60, 100 (mean 63.33), half the batch;
    # -actor_loss over the last 5000 steps (6000..10000) = 80
    # (no model.zip in these folders: no actor distance)
    assert rows[0] == "| assembly-v3/r2-seed0 | 2 | b = 10.0 | 31.7 (0.50 × 63.3) | 80.0 | 0.100 | 0.00 | – |"
    # rlpd trains on the env's rewards: 25, 50, 100 (mean 58.33); its run is not finished
    assert rows[1].startswith(
        "| assembly-v3/rlpd-seed0 (unfinished, at 10000 steps) | 2 | b = 0.0 | 29.2 (0.50 × 58.3)"
    )
    # STIR²'s actor loss holds a BC term: no value read from it, and no labels set beside it
    assert rows[2].split(" | ")[2:5] == ["–", "–", "–"]


def test_a_folder_without_a_log_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fdv = load_script("studies/few-demo-values/few_demo_values.py")
    monkeypatch.setattr(fdv, "_demo_episodes", lambda dataset_id, episodes: [_episode(3, True)])
    run = _run(tmp_path, "r2", {}, complete=True)
    for f in (run / "tensorboard").rglob("events*"):
        f.unlink()
    with pytest.raises(SystemExit, match="no TensorBoard event file"):
        fdv.main([str(run)])


def test_the_actor_distance_matches_a_loop_over_the_demo_rows(tmp_path: Path) -> None:
    pytest.importorskip("metaworld")
    from r2wrap.datasets import fit_to_env, load, to_transitions
    from r2wrap.training import TrainConfig, train
    from r2wrap.training.envs import env_maker

    fdv = load_script("studies/few-demo-values/few_demo_values.py")
    run = tmp_path / "bconly-seed0"
    dataset = "r2wrap/metaworld-reach-v3/expert-v0"
    options = {"relative_features": True}
    cfg = TrainConfig(
        "metaworld/reach-v3", method="bconly", steps=200, demos=dataset, demo_episodes=2, eval_every=200,
        eval_episodes=1, run_dir=str(run), env_options=options, hyper={"net_arch": [16]}, progress=False,
    )  # fmt: skip
    train(cfg)
    ds = load(dataset)
    env = env_maker("metaworld/reach-v3", options)(0)
    demos = fit_to_env(to_transitions(list(ds.iterate_episodes(range(2))), bonus=0), env)  # the first 2 episodes
    # in the env's form: the raw observation and the goal-relative features after it
    assert demos.observations.shape[1] == env.observation_space.shape[0] > ds.observation_space.shape[0]
    episodes = fdv._demo_episodes(dataset, 2)
    model = fdv._demos_and_model(run, episodes)[1]
    dists = []
    for obs, act in zip(demos.observations, demos.actions, strict=True):  # one row at a time
        a, _ = model.predict(obs, deterministic=True)
        dists.append(float(np.sqrt(((a - act) ** 2).sum())))
    assert fdv.actor_distance(run, episodes) == pytest.approx(np.mean(dists), rel=1e-5)
    assert len(dists) == sum(len(e.actions) for e in ds.iterate_episodes(range(2)))
