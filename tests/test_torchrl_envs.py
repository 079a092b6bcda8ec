"""TorchRL envs that carry the success flag, and R2ReplayBuffer fed by a real collector."""

from __future__ import annotations

import functools
import subprocess
import sys
from collections import defaultdict

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs import DoubleToFloat, RewardSum, SerialEnv  # noqa: E402

from r2wrap import InvalidParameterError, MissingSuccessSignalError, RewardRelabelWrapper, relabel_rewards  # noqa: E402
from r2wrap.testing.envs import TaggedEnv  # noqa: E402
from r2wrap.torchrl import R2ReplayBuffer, SuccessReader, make_batched_env, wrap_env  # noqa: E402


def tagged(env_id: int, success_at: list[int | None]) -> object:
    inner = TaggedEnv(success_at=success_at, max_episode_steps=6, env_id=env_id, terminate_on_success=True)
    return wrap_env(RewardRelabelWrapper(inner, gamma=0.95))


def test_wrapped_env_and_its_transforms_keep_is_success() -> None:
    env = tagged(0, [3])
    env.append_transform(DoubleToFloat())
    env.append_transform(RewardSum())
    td = env.rollout(10)
    assert td["next", "is_success"].reshape(-1).tolist() == [False, False, True]
    assert td["next", "step_count"].reshape(-1).tolist() == [1, 2, 3]


def test_real_collector_on_the_tagged_env_matches_relabel_rewards() -> None:
    # Two envs with different success patterns, a ring smaller than what is collected.
    makers = [functools.partial(tagged, 0, [3, None, 5]), functools.partial(tagged, 1, [None, 2, 6])]
    rb = R2ReplayBuffer(capacity=30, horizon=2, gamma=0.95, bonus=10.0, schedule_kwargs=dict(adaptive=False))
    collector = Collector(SerialEnv(2, makers), None, frames_per_batch=14, total_frames=84)
    seen: dict[tuple[int, int], list[tuple[int, float, bool, bool]]] = defaultdict(list)
    for batch in collector:
        assert batch.batch_size == (2, 7)
        rb.extend(batch)
        flat = batch.reshape(-1)
        tags = flat["observation"].long().tolist()
        cols = [flat["next", k].reshape(-1).tolist() for k in ("reward", "terminated", "is_success")]
        for (env_id, episode, step), r, te, su in zip(tags, *cols, strict=True):
            seen[env_id, episode].append((step, r, te, su))
    collector.shutdown()
    want: dict[tuple[int, int, int], float] = {}
    ended = 0
    for (env_id, episode), steps in seen.items():
        done = steps[-1][0] == 5 or steps[-1][2]  # the time limit (step index 5) or a termination
        ended += done
        success = done and steps[-1][2] and steps[-1][3]
        labelled = relabel_rewards([s[1] for s in steps], success, 2, 10.0)
        for (step, *_), r in zip(steps, labelled, strict=True):
            want[env_id, episode, step] = float(r)
    tags = [tuple(t) for t in rb.storage[: len(rb)]["observation"].long().tolist()]
    got = dict(zip(tags, rb.labelled_rewards().tolist(), strict=True))
    assert got == {t: want[t] for t in got}
    assert rb.finished_episodes == ended and rb.relabelled_episodes > 0


def test_env_without_a_success_signal() -> None:
    env = wrap_env(TaggedEnv(success_key=None))
    env.reset()
    with pytest.raises(
        MissingSuccessSignalError, match=r"step info has keys \[\], none of \['is_success', 'success'\]"
    ):
        env.rand_step()
    with pytest.raises(InvalidParameterError, match="`info_keys` should be a non-empty sequence"):
        SuccessReader("is_success")
    with pytest.raises(InvalidParameterError, match="`n_envs` should be an integer >= 1"):
        make_batched_env("metaworld/reach-v3", 0)


def test_batched_metaworld_env_through_a_collector() -> None:
    pytest.importorskip("metaworld")
    env = make_batched_env("metaworld/reach-v3", 2, seed=0, gamma=0.95, max_episode_steps=10)
    rb = R2ReplayBuffer(capacity=100, gamma=0.95)
    collector = Collector(env, None, frames_per_batch=40, total_frames=40)
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.batch_size == (2, 20)
    assert ("next", "is_success") in batch.keys(True, True) and ("collector", "traj_ids") in batch.keys(True, True)
    rb.extend(batch)
    assert rb.finished_episodes == int(batch["next", "done"].sum()) >= 4  # at least two 10-step cuts per env
    if rb.relabelled_episodes == 0:  # random actions: a success is very unlikely
        assert rb.labelled_rewards().tolist() == batch["next", "reward"].reshape(-1).tolist()


PARALLEL = """
import torch
from torchrl.collectors import Collector
from r2wrap.torchrl import R2ReplayBuffer, make_batched_env
if __name__ == "__main__":
    env = make_batched_env("metaworld/reach-v3", 2, seed=0, parallel=True, gamma=0.95, max_episode_steps=10)
    rb = R2ReplayBuffer(capacity=100, gamma=0.95)
    collector = Collector(env, None, frames_per_batch=40, total_frames=40)
    for batch in collector:
        rb.extend(batch)
    collector.shutdown()
    print("episodes", rb.finished_episodes, tuple(batch.batch_size))
"""


@pytest.mark.slow
def test_parallel_env_collector(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """ParallelEnv (spawned workers) works under a main guard (about 45 s on 2 busy cores)."""
    pytest.importorskip("metaworld")
    script = tmp_path / "parallel.py"
    script.write_text(PARALLEL)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "episodes 4 (2, 20)" in out.stdout


def test_import_r2wrap_does_not_import_torchrl() -> None:
    code = "import sys, r2wrap; print('torchrl' in sys.modules, 'tensordict' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "False False"


def test_missing_torchrl_names_the_install(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    from r2wrap import DependencyNotInstalled

    for name in [m for m in sys.modules if m == "r2wrap.torchrl" or m.startswith("r2wrap.torchrl.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "torchrl", None)  # import torchrl now raises ImportError
    with pytest.raises(DependencyNotInstalled, match=r"torchrl is not installed; run `pip install"):
        importlib.import_module("r2wrap.torchrl")
