"""SB3's own replay-buffer tests with r2wrap's buffers standing in for SB3's, and a differential test.

The vendored files in ``tests/sb3_upstream/`` (SB3 2.9.2, unmodified, see its README) are executed
once per family of stand-ins, with ``ReplayBuffer``, ``DictReplayBuffer`` and ``NStepReplayBuffer``
resolved to r2wrap's buffers where the file imports them from ``stable_baselines3.common.buffers``;
their test functions are collected here, one class per family (``test_run``, which uses SB3's own
n-step path, gets the family's n-step buffer there). SB3's tests build buffers without the R²
options, so each stand-in is the r2wrap class with keyword defaults: the learner's γ (SB3's default
0.99; a test that passes its own ``gamma`` keeps it) and, for the demo mix, ``demo_fraction=0`` and
the bonus 0. Where SB3's test assumes what the R² buffers change on purpose, ``BY_DESIGN`` names it
and the test must fail with that error (a strict xfail).

Below the vendored tests, ``test_*_matches_sb3`` state the differential property itself: fed the
same transitions, each r2wrap buffer stores the same arrays as SB3's own buffer and draws the same
seeded samples; with a bonus, its rewards are SB3's plus the bonus of a slow reference loop, and an
SB3 buffer holding those rewards samples exactly what the r2wrap buffer samples.
"""

from __future__ import annotations

import ast
import builtins
import hashlib
import types
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3
import torch as th
from _pytest.assertion.rewrite import rewrite_asserts
from stable_baselines3 import DQN
from stable_baselines3.common import buffers as sb3_buffers
from stable_baselines3.common import off_policy_algorithm
from stable_baselines3.common.buffers import DictReplayBuffer, NStepReplayBuffer, ReplayBuffer

from r2wrap import MissingSuccessSignalError
from r2wrap.sb3 import (
    DemoMixReplayBuffer,
    R2DemoMixReplayBuffer,
    R2DictReplayBuffer,
    R2NStepReplayBuffer,
    R2ReplayBuffer,
)
from r2wrap.sb3.demo_mix import DemoMixNStepReplayBuffer, R2DemoMixNStepReplayBuffer

UPSTREAM = Path(__file__).parent / "sb3_upstream"
UPSTREAM_VERSION = (2, 9, 2)
#: The vendored files and their sha256, as in the sdist (and in ``sb3_upstream/README.md``).
UPSTREAM_FILES = {
    "test_buffers.py": "832789cd5d9aab05413e673cd2d7b1c6e3c97be15e4d985d7bf7f6827f086771",
    "test_n_step_replay.py": "5c8d101afc6f8326740a3f56d87314de857fdf76913e2b756694a71d367c0e24",
}
GAMMA = 0.99  # SB3's default γ, of its algorithms and of its NStepReplayBuffer

#: Vendored tests that train models: kept out of the default suite (``-m slow`` runs them).
SLOW = {"test_run": "three learn() runs per family"}

#: Vendored tests that exercise no replay buffer: not collected.
NOT_COLLECTED = {
    "test_env": "checks SB3's own dummy envs",
    "test_custom_rollout_buffer": "on-policy rollout buffers (A2C)",
}


def stand_in(cls: type, **defaults: Any) -> type:
    """``cls`` with keyword defaults that SB3's tests do not pass; a keyword the test passes wins."""

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        super(new, self).__init__(*args, **{**defaults, **kwargs})

    new = type(cls.__name__, (cls,), {"__init__": __init__, "__module__": __name__, "__qualname__": cls.__name__})
    return new


@dataclass(frozen=True)
class Family:
    """The stand-ins for SB3's buffer classes in one run of the vendored tests."""

    name: str
    stand_ins: dict[str, type]
    r2: bool  # R² bookkeeping: a terminated episode needs a success signal


# There is no dict demo-mix buffer: every family runs the dict cases with R2DictReplayBuffer (they are fast).
FAMILIES = (
    Family(
        "R2",
        {
            "ReplayBuffer": stand_in(R2ReplayBuffer, gamma=GAMMA),
            "DictReplayBuffer": stand_in(R2DictReplayBuffer, gamma=GAMMA),
            "NStepReplayBuffer": stand_in(R2NStepReplayBuffer, gamma=GAMMA),
        },
        r2=True,
    ),
    Family(
        "R2DemoMix",
        {
            "ReplayBuffer": stand_in(R2DemoMixReplayBuffer, gamma=GAMMA, bonus=0.0, demo_fraction=0.0),
            "DictReplayBuffer": stand_in(R2DictReplayBuffer, gamma=GAMMA, bonus=0.0),
            "NStepReplayBuffer": stand_in(R2DemoMixNStepReplayBuffer, gamma=GAMMA, bonus=0.0, demo_fraction=0.0),
        },
        r2=True,
    ),
    Family(  # an env declared to report no success: SB3's terminal steps are failures, nothing refused
        "R2NoSuccessSignal",
        {
            "ReplayBuffer": stand_in(R2ReplayBuffer, gamma=GAMMA, success_signal=False),
            "DictReplayBuffer": stand_in(R2DictReplayBuffer, gamma=GAMMA, success_signal=False),
            "NStepReplayBuffer": stand_in(R2NStepReplayBuffer, gamma=GAMMA, success_signal=False),
        },
        r2=False,
    ),
    Family(
        "DemoMix",
        {
            "ReplayBuffer": stand_in(DemoMixReplayBuffer, demo_fraction=0.0),
            "DictReplayBuffer": stand_in(R2DictReplayBuffer, gamma=GAMMA),
            "NStepReplayBuffer": stand_in(DemoMixNStepReplayBuffer, gamma=GAMMA, demo_fraction=0.0),
        },
        r2=False,
    ),
)


class ByDesign(NamedTuple):
    """The error an R² family's run of a vendored test must end in, why, and for which parameters."""

    error: type[Exception]
    why: str
    applies: Callable[[dict[str, Any]], bool] = lambda params: True


_NO_SUCCESS_SIGNAL = (
    "a terminated step without a success key: an R² buffer must know whether the episode succeeded "
    "(SB3's env reports no success; only a time-limit cut needs none)"
)

#: SB3 tests that assume what the R² buffers change on purpose: they must fail with that error.
BY_DESIGN = {
    "test_nstep_early_termination": ByDesign(MissingSuccessSignalError, _NO_SUCCESS_SIGNAL),
    "test_run": ByDesign(
        MissingSuccessSignalError, f"CartPole ends in {_NO_SUCCESS_SIGNAL}", lambda params: params["model_class"] is DQN
    ),
}


def load_upstream(filename: str, stand_ins: dict[str, type], tag: str) -> types.ModuleType:
    """Execute a vendored SB3 test file with its SB3 buffer imports resolved to ``stand_ins``.

    The file is compiled from its own path (tracebacks point into it) with pytest's assertion
    rewriting; only ``from stable_baselines3.common.buffers import ...`` inside it is redirected.
    """
    path = UPSTREAM / filename

    def redirected_import(name: str, globals: Any = None, locals: Any = None, fromlist: Any = (), level: int = 0):
        module = builtins.__import__(name, globals, locals, fromlist, level)
        if name != sb3_buffers.__name__ or not fromlist:
            return module
        view = types.ModuleType(name)
        vars(view).update(vars(module))
        vars(view).update(stand_ins)
        return view

    module = types.ModuleType(f"sb3_upstream.{tag}.{path.stem}")
    module.__file__ = str(path)
    vars(module)["__builtins__"] = {**vars(builtins), "__import__": redirected_import}
    source = path.read_bytes()
    tree = ast.parse(source, filename=str(path))
    rewrite_asserts(tree, source, str(path))
    exec(compile(tree, str(path), "exec"), vars(module))
    return module


def _upstream_class(family: Family) -> type:
    tests: dict[str, Any] = {"family": family}
    for filename in UPSTREAM_FILES:
        module = load_upstream(filename, family.stand_ins, family.name)
        for name, fn in vars(module).items():
            if name.startswith("test_") and callable(fn) and name not in NOT_COLLECTED:
                tests[name] = staticmethod(pytest.mark.slow(fn) if name in SLOW else fn)
    return type(f"TestUpstream{family.name}", (), tests)


_OLDER_SB3 = tuple(int(p) for p in stable_baselines3.__version__.split(".")[:3] if p.isdigit()) < UPSTREAM_VERSION
for _family in FAMILIES:
    _cls = _upstream_class(_family)
    _cls = pytest.mark.skipif(_OLDER_SB3, reason=f"vendored from SB3 {UPSTREAM_VERSION}; installed is older")(_cls)
    globals()[_cls.__name__] = _cls


@pytest.fixture(autouse=True)
def _upstream_rules(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    family: Family | None = getattr(request.cls, "family", None)
    if family is None:
        return
    name = request.node.originalname
    params = request.node.callspec.params if hasattr(request.node, "callspec") else {}
    if name == "test_run":  # SB3's own n-step path (no replay_buffer_class): it builds the stand-in
        monkeypatch.setattr(off_policy_algorithm, "NStepReplayBuffer", family.stand_ins["NStepReplayBuffer"])
    rule = BY_DESIGN.get(name)
    if family.r2 and rule is not None and rule.applies(params):
        request.applymarker(pytest.mark.xfail(raises=rule.error, strict=True, reason=rule.why))


@pytest.mark.parametrize("filename", list(UPSTREAM_FILES))
def test_vendored_sb3_file_is_unmodified(filename: str) -> None:
    assert hashlib.sha256((UPSTREAM / filename).read_bytes()).hexdigest() == UPSTREAM_FILES[filename]


# -- the differential test ------------------------------------------------------------------------

N_ENVS, SIZE, STEPS, HORIZON = 2, 24, 45, 2
ROWS = SIZE // N_ENVS  # SB3 keeps buffer_size // n_envs rows: the ring wraps almost four times


class Step(NamedTuple):
    obs: Any
    next_obs: Any
    action: np.ndarray
    reward: np.ndarray
    done: np.ndarray
    infos: list[dict[str, Any]]


#: How an episode may end: the info of its last step (SB3's VecEnv writes ``TimeLimit.truncated``).
ENDS = {
    "success": {"is_success": True},
    "failure": {"is_success": False},
    "cut": {"TimeLimit.truncated": True},  # no success key: a time-limit cut needs none
    "cut with success": {"TimeLimit.truncated": True, "is_success": True},  # never a success
}


def stream(rng: np.random.Generator, ends: list[str], dict_obs: bool) -> Iterator[Step]:
    """``STEPS`` vector steps of ``N_ENVS`` tagged episodes: observation ``[env, episode, t]``.

    Each episode runs 1-6 steps and ends as one of ``ends``, drawn at random; the next observation
    of a step is the observation of the step after it in the same episode (so nothing reads as a reset).
    """
    episode, t = np.zeros(N_ENVS, dtype=int), np.zeros(N_ENVS, dtype=int)
    length = rng.integers(1, 7, N_ENVS)
    kind = rng.choice(ends, N_ENVS)

    def tag(ep: np.ndarray, step: np.ndarray) -> Any:
        flat = np.stack([np.arange(N_ENVS), ep, step], axis=1).astype(np.float32)
        return {"observation": flat, "achieved_goal": flat[:, 1:] * 0.5} if dict_obs else flat

    for _ in range(STEPS):
        done = t + 1 == length
        infos = [dict(ENDS[kind[e]]) if done[e] else {} for e in range(N_ENVS)]
        yield Step(
            tag(episode, t),
            tag(episode, t + 1),
            rng.uniform(-1, 1, (N_ENVS, 1)).astype(np.float32),
            rng.normal(size=N_ENVS).astype(np.float32),
            done,
            infos,
        )
        t += 1
        for e in np.flatnonzero(done):
            episode[e], t[e], length[e], kind[e] = episode[e] + 1, 0, rng.integers(1, 7), rng.choice(ends)


def reference_rewards(steps: list[Step], bonus: float) -> np.ndarray:
    """What R² leaves in a ring of ``ROWS`` rows, written one transition at a time (the obvious loop).

    Every write stores the raw reward; when an episode ends in success (terminated, success on),
    its last ``HORIZON`` steps before the success step that the ring still holds get ``+ bonus``.
    """
    ring = np.zeros((ROWS, N_ENVS), dtype=np.float32)
    running: list[list[int]] = [[] for _ in range(N_ENVS)]  # write counts of each running episode
    for count, step in enumerate(steps):
        ring[count % ROWS] = step.reward
        for e in range(N_ENVS):
            running[e].append(count)
            if not step.done[e]:
                continue
            info = step.infos[e]
            if info.get("is_success") and not info.get("TimeLimit.truncated"):
                for k in running[e][-1 - HORIZON : -1]:
                    if count - k < ROWS:  # row k % ROWS still holds step k
                        ring[k % ROWS, e] += np.float32(bonus)
            running[e] = []
    return ring


SPACES = {
    False: gym.spaces.Box(-100, 100, (3,), dtype=np.float32),
    True: gym.spaces.Dict(
        {"observation": gym.spaces.Box(-100, 100, (3,)), "achieved_goal": gym.spaces.Box(-100, 100, (2,))}
    ),
}
ACTIONS = gym.spaces.Box(-1, 1, (1,), dtype=np.float32)

GAMMA_DIFF = 0.9
R2_KW = {"horizon": HORIZON, "gamma": GAMMA_DIFF, "schedule_kwargs": {"adaptive": False, "decay": False}}
NSTEP = {"n_steps": 3, "gamma": GAMMA_DIFF}  # SB3's n-step discount, and the R² buffers' one γ
R2_NSTEP_KW = {k: v for k, v in R2_KW.items() if k != "gamma"}  # γ comes with NSTEP
DEMO_MIX_OFF = {"demo_fraction": 0.0}


class Pair(NamedTuple):
    sb3: type
    ours: type
    kwargs: dict[str, Any]  # for both
    ours_kwargs: dict[str, Any]  # for the r2wrap buffer only
    r2: bool = True


PAIRS = {
    "R2ReplayBuffer": Pair(ReplayBuffer, R2ReplayBuffer, {}, R2_KW),
    "R2ReplayBuffer, no timeout handling": Pair(
        ReplayBuffer, R2ReplayBuffer, {"handle_timeout_termination": False}, R2_KW
    ),
    "R2ReplayBuffer, optimize_memory_usage": Pair(
        ReplayBuffer, R2ReplayBuffer, {"optimize_memory_usage": True, "handle_timeout_termination": False}, R2_KW
    ),
    "R2DictReplayBuffer": Pair(DictReplayBuffer, R2DictReplayBuffer, {}, R2_KW),
    "R2NStepReplayBuffer": Pair(NStepReplayBuffer, R2NStepReplayBuffer, NSTEP, R2_NSTEP_KW),
    "R2DemoMixReplayBuffer": Pair(ReplayBuffer, R2DemoMixReplayBuffer, {}, {**R2_KW, **DEMO_MIX_OFF}),
    "R2DemoMixNStepReplayBuffer": Pair(
        NStepReplayBuffer, R2DemoMixNStepReplayBuffer, NSTEP, {**R2_NSTEP_KW, **DEMO_MIX_OFF}
    ),
    "DemoMixReplayBuffer": Pair(ReplayBuffer, DemoMixReplayBuffer, {}, DEMO_MIX_OFF, r2=False),
    "DemoMixNStepReplayBuffer": Pair(NStepReplayBuffer, DemoMixNStepReplayBuffer, NSTEP, DEMO_MIX_OFF, r2=False),
}


def build(pair: Pair, bonus: float | None = None, **extra: Any) -> tuple[ReplayBuffer, ReplayBuffer]:
    """SB3's buffer and the r2wrap one, same size and spaces; ``bonus`` and ``extra`` go to the r2wrap one."""
    space = SPACES[issubclass(pair.sb3, DictReplayBuffer)]
    args = (SIZE, space, ACTIONS)
    ours_kwargs = {**pair.ours_kwargs, **({} if bonus is None else {"bonus": bonus}), **extra}
    ref = pair.sb3(*args, device="cpu", n_envs=N_ENVS, **pair.kwargs)
    ours = pair.ours(*args, device="cpu", n_envs=N_ENVS, **pair.kwargs, **ours_kwargs)
    return ref, ours


def feed(buffers: tuple[ReplayBuffer, ...], steps: list[Step]) -> None:
    for step in steps:
        for buf in buffers:
            buf.add(*step[:5], [dict(info) for info in step.infos])


STORED = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def assert_same_storage(ref: ReplayBuffer, ours: ReplayBuffer, skip: tuple[str, ...] = ()) -> None:
    assert (ours.pos, ours.full) == (ref.pos, ref.full)
    for name in STORED:
        if name in skip:
            continue
        want, got = getattr(ref, name, None), getattr(ours, name, None)
        if isinstance(want, dict):
            assert want.keys() == got.keys(), name
            for key in want:
                np.testing.assert_array_equal(got[key], want[key], err_msg=f"{name}[{key!r}]")
        elif want is None:  # optimize_memory_usage: no next_observations
            assert got is None, name
        else:
            np.testing.assert_array_equal(got, want, err_msg=name)


def assert_same_samples(ref: ReplayBuffer, ours: ReplayBuffer, seeds: range = range(3), batch: int = 32) -> None:
    """The same draws from the global ``np.random`` (which SB3's ``sample`` uses) give the same batch."""
    for seed in seeds:
        np.random.seed(seed)
        want = ref.sample(batch)
        np.random.seed(seed)
        got = ours.sample(batch)
        assert type(got)._fields == type(want)._fields
        for field, a, b in zip(type(want)._fields, want, got, strict=True):
            if isinstance(a, dict):
                assert all(th.equal(a[k], b[k]) for k in a), field
            elif a is None:
                assert b is None, field
            else:
                assert th.equal(a, b), (seed, field)


@pytest.mark.parametrize("name", list(PAIRS))
def test_buffer_fed_sb3_style_episodes_matches_sb3(name: str, rng: np.random.Generator) -> None:
    """SB3's test envs: episodes end by a time limit, with no success key; everything is SB3's."""
    pair = PAIRS[name]
    ref, ours = build(pair)
    steps = list(stream(rng, ["cut"], dict_obs=ref.__class__ is DictReplayBuffer))
    feed((ref, ours), steps)
    assert_same_storage(ref, ours)
    assert_same_samples(ref, ours)


@pytest.mark.parametrize("name", list(PAIRS))
def test_buffer_with_bonus_zero_matches_sb3(name: str, rng: np.random.Generator) -> None:
    """Successes, failures and time-limit cuts, with the bonus 0: nothing differs from SB3."""
    pair = PAIRS[name]
    ref, ours = build(pair, bonus=0.0 if pair.r2 else None)
    steps = list(stream(rng, list(ENDS), dict_obs=ref.__class__ is DictReplayBuffer))
    feed((ref, ours), steps)
    assert_same_storage(ref, ours)
    assert_same_samples(ref, ours)


@pytest.mark.parametrize("name", [n for n, p in PAIRS.items() if p.r2])
def test_buffer_with_bonus_is_sb3_plus_the_reference_bonus(name: str, rng: np.random.Generator) -> None:
    """With a bonus only ``rewards`` differ, by the reference loop's bonus; samples follow from them."""
    pair = PAIRS[name]
    ref, ours = build(pair, bonus=3.0)
    steps = list(stream(rng, list(ENDS), dict_obs=ref.__class__ is DictReplayBuffer))
    feed((ref, ours), steps)
    want = reference_rewards(steps, 3.0)
    assert (want != ref.rewards).any()  # the stream has bonus rows in the ring
    np.testing.assert_array_equal(ref.rewards, reference_rewards(steps, 0.0))
    np.testing.assert_array_equal(ours.rewards, want)
    assert_same_storage(ref, ours, skip=("rewards",))
    ref.rewards[:] = want  # SB3's own sampling (n-step sums too) over the reference rewards
    assert_same_samples(ref, ours)


@pytest.mark.parametrize("check_continuity", [False, True])
@pytest.mark.parametrize("name", ["R2ReplayBuffer", "R2NStepReplayBuffer", "DemoMixReplayBuffer"])
def test_undeclared_reset_is_stored_as_sb3_stores_it(
    name: str, check_continuity: bool, rng: np.random.Generator
) -> None:
    """A reset mid-episode that nobody declares: nothing is guessed, the arrays are SB3's. With the
    opt-in ``check_continuity=True`` the abandoned episodes' last row is a cut (``dones=1, timeouts=1``),
    the one difference, where SB3 would join each abandoned episode to the next one."""
    pair = PAIRS[name]
    ref, ours = build(pair, bonus=0.0 if pair.r2 else None, check_continuity=check_continuity)
    steps = list(stream(rng, ["cut"], dict_obs=False))
    k = next(i for i, s in enumerate(steps) if i > ROWS and not s.done.any())  # both envs run on after step k
    reset = steps[k + 1]._replace(obs=steps[k + 1].obs + 50.0)  # both envs continue elsewhere
    feed((ref, ours), [*steps[: k + 1], reset])
    if check_continuity:
        row = k % ROWS
        np.testing.assert_array_equal(ours.dones[row], [1.0, 1.0])
        np.testing.assert_array_equal(ours.timeouts[row], [1.0, 1.0])
        ref.dones[row], ref.timeouts[row] = 1.0, 1.0
    assert_same_storage(ref, ours)
