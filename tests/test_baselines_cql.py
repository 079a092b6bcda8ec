"""The recipe's ``cql_weight``: a conservative term on the policy's actions in every learner's critic loss."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure

from r2wrap.baselines import build, defaults
from r2wrap.baselines._sac import Batch, HookedSAC
from r2wrap.baselines._toy import toy_demos
from r2wrap.errors import InvalidParameterError
from r2wrap.testing.envs import TaggedEnv
from tests._stubs import StubCritic, stub

T = th.tensor


def _tiny(**hyper: object) -> dict[str, object]:
    return {"net_arch": [8], "batch_size": 16, "learning_starts": 0, **hyper}


def test_the_gap_by_hand() -> None:
    model = stub(HookedSAC("MlpPolicy", TaggedEnv(), policy_kwargs=dict(net_arch=[4]), seed=0))
    obs, actions = T([[1.0, 0, 0], [3.0, 0, 0], [0.0, 0, 0]]), T([[0.2], [-0.4], [1.0]])
    zeros = th.zeros(3, 1)
    batch = Batch(obs, actions, obs, zeros, zeros)
    current_q = StubCritic()(obs, actions)
    # Q1: mean(ã − a) = .5 − mean(a) = .5 − .2667; Q2: twice that; the mean over the two critics: 1.5 × .2333
    want = 1.5 * (0.5 - float(actions.mean()))
    assert float(model._cql_gap(batch, current_q)) == pytest.approx(want, rel=1e-6)
    assert model._logs["cql_gap"] == [pytest.approx(want, rel=1e-6)]


def test_the_default_is_sb3_sac_and_a_weight_swaps_in_hooked_sac() -> None:
    assert all(defaults(m)["cql_weight"] == 0.0 for m in ("sac", "r2", "stir2", "rlpd", "ibrl", "bconly"))
    plain, _ = build("r2", TaggedEnv(), demos=toy_demos(), seed=0, hyper=_tiny())
    assert type(plain) is SAC
    model, _ = build("r2", TaggedEnv(), demos=toy_demos(), seed=0, hyper=_tiny(cql_weight=2.0))
    assert type(model) is HookedSAC and model.cql_weight == 2.0
    for method in ("sac", "demo", "fd", "bc", "sail", "stir2", "rlpd", "ibrl"):
        demos = None if method == "sac" else toy_demos()
        m, _ = build(method, TaggedEnv(), demos=demos, seed=0, hyper=_tiny(cql_weight=0.5))
        assert isinstance(m, HookedSAC) and m.cql_weight == 0.5, method


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "1", True])
def test_a_bad_weight_is_refused(bad: object) -> None:
    with pytest.raises(InvalidParameterError, match="`cql_weight` should be a finite number >= 0"):
        build("r2", TaggedEnv(), demos=toy_demos(), seed=0, hyper=_tiny(cql_weight=bad))


def _fill(model: SAC, n: int = 300) -> None:
    """Stored actions uniform in [-1, 1], reward 2a: the policy's best action (a = 1) is above most of them."""
    rng = np.random.default_rng(0)
    for t in range(n):
        a = rng.uniform(-1, 1, (1, 1))
        model.replay_buffer.add(
            rng.normal(size=(1, 3)), rng.normal(size=(1, 3)), a,
            2 * a[0], np.array([t % 10 == 9]), [{"TimeLimit.truncated": False}],
        )  # fmt: skip


def _gap_after(weight: float, steps: int = 150) -> tuple[float, dict[str, float]]:
    """The critics' mean Q(s, ã) − Q(s, a) over the stored rows after ``steps`` updates."""
    model = HookedSAC(
        "MlpPolicy", TaggedEnv(), policy_kwargs=dict(net_arch=[16]), seed=1, learning_starts=0, learning_rate=3e-3
    )
    model.cql_weight = weight
    _fill(model)
    model.set_logger(configure(None, [""]))
    th.manual_seed(0)
    model.train(gradient_steps=steps, batch_size=32)
    data = model.replay_buffer._get_samples(np.arange(300))
    with th.no_grad():
        pi, _ = model.actor.action_log_prob(data.observations)
        gap = th.cat(model.critic(data.observations, pi), 1) - th.cat(model.critic(data.observations, data.actions), 1)
    return float(gap.mean()), dict(model.logger.name_to_value)


def test_the_term_lowers_the_policys_values_against_the_stored_actions() -> None:
    free, logs_free = _gap_after(0.0)  # measured: .84 (the actor has moved up, towards a = 1)
    held, logs = _gap_after(5.0)  # measured: .10
    assert held < free / 3, (held, free)
    assert "train/cql_loss" not in logs_free and "train/cql_gap" not in logs_free
    assert logs["train/cql_loss"] == pytest.approx(5.0 * logs["train/cql_gap"], rel=1e-6)


def test_save_and_load_keep_the_weight(tmp_path: Path) -> None:
    model, _ = build("r2", TaggedEnv(), demos=toy_demos(), seed=0, hyper=_tiny(cql_weight=1.5))
    model.save(tmp_path / "m.zip")
    assert HookedSAC.load(tmp_path / "m.zip", env=TaggedEnv()).cql_weight == 1.5


@pytest.mark.parametrize("her", [False, True])
def test_dict_observations_take_the_term(her: bool) -> None:
    """``r2`` on FetchReach's Dict observations (SB3's MultiInputPolicy), with and without HER."""
    gym = pytest.importorskip("gymnasium")
    gymnasium_robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(gymnasium_robotics)
    hyper = {"net_arch": [8], "batch_size": 8, "learning_starts": 60, "cql_weight": 1.0, "her": her}
    model, callbacks = build("r2", gym.make("FetchReach-v4"), demos=None, seed=0, hyper=hyper)
    assert type(model) is HookedSAC
    model.learn(120, callback=callbacks)
    gap = model.logger.name_to_value["train/cql_gap"]
    assert np.isfinite(gap) and model.logger.name_to_value["train/cql_loss"] == pytest.approx(gap)
