"""Record a scripted expert into a Minari dataset, from whole numpy arrays (no jax needed).

Minari's ``DataCollector`` (and ``EpisodeBuffer.add_step_data``) need jax to record step by step;
``minari.create_dataset_from_buffers`` does not when each ``EpisodeBuffer`` is built from whole
arrays, which is what happens here.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from r2wrap._deps import require
from r2wrap._validate import check_int, is_int
from r2wrap.datasets.digest import content_digest
from r2wrap.datasets.ids import dataset_id
from r2wrap.errors import InvalidParameterError
from r2wrap.success import read_success
from r2wrap.tasks import episode_limit, for_task, make_env, resolve_task
from r2wrap.tasks.metaworld.experts import Expert

__all__ = ["CODE_PERMALINK", "INFO_KEYS", "RecordedEpisode", "build_dataset", "record_episode"]

#: Where the code that built a dataset lives (stored as ``code_permalink``). There is no public
#: repository URL yet; when there is, put ``https://.../blob/v{version}/r2wrap/datasets/build.py``
#: here and rerun ``datasets/build_all.py`` (metadata.json and SHA256SUMS change, the arrays do not).
CODE_PERMALINK = "r2wrap=={version}:r2wrap/datasets/build.py"

#: Per-step infos stored (row 0 belongs to the reset): ``success`` (bool, what R² reads) and
#: ``env_reward`` (Meta-World's dense reward; NaN in row 0, which the reset does not measure).
#: Meta-World's other metrics (near_object, grasp_reward, ...) are left out: each info field costs
#: an HDF5 dataset per episode (~2.4 kB of index each, more than its data), and replaying an
#: episode's stored seed and actions gives them back.
INFO_KEYS: tuple[str, ...] = ("success", "env_reward")

#: The packages whose versions the metadata records, by suite.
_REQUIREMENTS: dict[str, tuple[str, ...]] = {
    "metaworld": ("r2wrap", "metaworld", "mujoco", "gymnasium", "minari", "numpy", "h5py"),
    "robotics": ("r2wrap", "gymnasium-robotics", "mujoco", "gymnasium", "minari", "numpy", "h5py"),
    "pybullet": ("r2wrap", "pybullet", "gymnasium", "minari", "numpy", "h5py"),
}


Observations = NDArray[np.floating] | dict[str, NDArray[np.floating]]


@dataclass(frozen=True)
class RecordedEpisode:
    """One episode as arrays (T steps): observations (T+1, ...), actions (T, 4), infos rows T+1.

    Array observations are float32 (Meta-World's own dtype); Dict observations (Fetch) are a dict of
    (T+1, ...) arrays, one per key, in the env's dtype (float64).
    """

    seed: int
    observations: Observations
    actions: NDArray[np.float32]
    rewards: NDArray[np.float64]
    terminations: NDArray[np.bool_]
    truncations: NDArray[np.bool_]
    infos: dict[str, NDArray[Any]]

    @property
    def success(self) -> bool:
        """Whether the episode ended in success (its last step)."""
        return bool(self.infos["success"][-1])

    def __len__(self) -> int:
        return len(self.rewards)


def _info_row(info: dict[str, Any], reset: bool) -> dict[str, Any]:
    row: dict[str, Any] = {"success": bool(read_success(info))}  # the wrapper's verdict (False at reset)
    for key in INFO_KEYS[1:]:
        row[key] = np.nan if reset or key not in info else float(info[key])
    return row


def record_episode(env: Any, expert: Any, seed: int) -> RecordedEpisode:
    """Run ``expert`` on ``env`` (an R²-form env) for one episode from ``reset(seed=seed)``."""
    obs, info = env.reset(seed=seed)
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    rows = [_info_row(info, reset=True)]
    terminated = truncated = False
    while not (terminated or truncated):
        action = expert(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        rows.append(_info_row(info, reset=False))
    infos = {key: np.array([row[key] for row in rows]) for key in INFO_KEYS}
    return RecordedEpisode(
        seed=int(seed),
        observations=_stack_observations(observations, env.observation_space),
        actions=np.asarray(actions, dtype=np.float32),
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=np.asarray(terms, dtype=bool),
        truncations=np.asarray(truncs, dtype=bool),
        infos=infos,
    )


def _stack_observations(observations: list[Any], space: Any) -> Observations:
    if isinstance(observations[0], dict):  # Dict observations: one array per key, the space's dtype
        return {key: np.asarray([obs[key] for obs in observations], dtype=space[key].dtype) for key in observations[0]}
    return np.asarray(observations, dtype=np.float32)


def _episode_seeds(seed: int, attempt: int) -> tuple[int, int]:
    # Each attempt gets its own env seed and noise seed, so any episode can be replayed on its own.
    env_seed, noise_seed = np.random.SeedSequence([seed, attempt]).generate_state(2)
    return int(env_seed), int(noise_seed)


@contextlib.contextmanager
def _minari_root(root: Path) -> Iterator[None]:
    # create_dataset_from_buffers writes under MINARI_DATASETS_PATH; point it at `root` meanwhile.
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _requirements(suite: str) -> list[str]:
    out = []
    for name in _REQUIREMENTS[suite]:
        with contextlib.suppress(importlib_metadata.PackageNotFoundError):
            out.append(f"{name}=={importlib_metadata.version(name)}")
    return out


def _default_root() -> Path:
    env = os.environ.get("MINARI_DATASETS_PATH")
    return Path(env) if env else Path.home() / ".minari" / "datasets"


def _validate(episodes: object, seed: object, max_attempts: object) -> None:
    n = check_int("episodes", episodes)
    check_int("seed", seed, 0)
    if max_attempts is not None and not is_int(max_attempts, n):
        raise InvalidParameterError(f"`max_attempts` should be an integer >= episodes ({n}). Received {max_attempts!r}")


def build_dataset(
    task: str,
    episodes: int = 100,
    seed: int = 0,
    noise: float = 0.0,
    *,
    version: int = 0,
    out: str | os.PathLike[str] | None = None,
    keep_failed: bool = False,
    max_attempts: int | None = None,
    overwrite: bool = False,
    progress: bool = True,
) -> Any:
    """Record ``episodes`` episodes of the scripted expert into a Minari dataset.

    Note:
        The env is :func:`r2wrap.tasks.make_env` (sparse R = 100, ends on success, the task's
        episode limit), recorded in the dataset so ``recover_environment()`` rebuilds it. Attempt
        ``i`` resets with a seed drawn from ``SeedSequence([seed, i])`` (stored per episode) and its
        own noise seed, so the same arguments give the same arrays. Failed attempts are dropped
        unless ``keep_failed``; the metadata stores ``expert_success_rate`` (successes / attempts)
        and ``success_reward``.

    Example:
        >>> import tempfile
        >>> with tempfile.TemporaryDirectory() as root:
        ...     ds = build_dataset("metaworld/reach-v3", episodes=2, out=root, progress=False)
        ...     ds.total_episodes, ds.storage.metadata["expert_success_rate"], ds.storage.metadata["dataset_id"]
        (2, 1.0, 'r2wrap/metaworld-reach-v3/expert-v0')

    Args:
        task: a task name (``"metaworld/reach-v3"``).
        episodes: how many episodes the dataset holds.
        seed: the seed of the whole build.
        noise: standard deviation of Gaussian action noise (also in the id: ``expert-noise0p1-v0``).
        version: which expert records (also in the id: ``expert-v1``): 0, the suite's; reach-v3's 1,
            ``FingersReachPolicy`` (r2wrap.tasks.metaworld.experts) (``r2wrap.tasks.EXPERT_VERSIONS``).
        out: the datasets root to write under (default: ``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``).
        keep_failed: keep failed episodes too (then ``episodes`` counts attempts).
        max_attempts: give up after this many attempts (default ``10 * episodes``).
        overwrite: replace an existing dataset of the same id under ``out``.
        progress: show a tqdm progress bar on stderr.

    Returns:
        The new ``minari.MinariDataset``.

    Raises:
        InvalidParameterError: a bad argument, an existing dataset without ``overwrite``, or an
            expert that does not reach ``episodes`` successes within ``max_attempts``.
    """
    minari = require("minari")
    tqdm = require("tqdm")
    name = resolve_task(task)
    _validate(episodes, seed, max_attempts)
    expert: Any = for_task(name, noise=noise, version=version)  # refuses a version the task lacks
    ds_id = dataset_id(name, noise, version)
    root = Path(out).resolve() if out is not None else _default_root()  # Minari changes directory
    target = root / ds_id
    if target.exists() and not overwrite:
        raise InvalidParameterError(f"{target} already exists; pass overwrite=True (--force) to rebuild it")
    limit = max_attempts if max_attempts is not None else 10 * episodes
    env = make_env(name)
    kept: list[RecordedEpisode] = []
    attempts = successes = 0
    bar = tqdm.tqdm(total=episodes, desc=f"{ds_id}", unit="ep", disable=not progress)
    while len(kept) < episodes and attempts < limit:
        env_seed, noise_seed = _episode_seeds(seed, attempts)
        expert.rng = np.random.default_rng(noise_seed)
        with warnings.catch_warnings():
            # The recorded rewards are the sparse ones; the wrapper's bonus report is not stored.
            warnings.filterwarnings("ignore", message=r".*no `gamma` given")
            episode = record_episode(env, expert, env_seed)
        attempts += 1
        successes += episode.success
        if episode.success or keep_failed:
            kept.append(episode)
            bar.update(1)
        bar.set_postfix(success_rate=f"{successes / attempts:.2f}")
    bar.close()
    if len(kept) < episodes:
        raise InvalidParameterError(
            f"the {name} expert (noise {noise}) succeeded {successes} times in {attempts} attempts, fewer "
            f"than `episodes`={episodes}; lower the noise, raise `max_attempts` or pass keep_failed=True"
        )
    if target.exists():  # only now, so a failed rebuild leaves the old dataset in place
        shutil.rmtree(target)
    facts = dict(
        seed=seed, noise=noise, version=version, attempts=attempts, successes=successes, keep_failed=keep_failed
    )
    return _write(minari, ds_id, root, env, kept, facts)


def _write(minari: Any, ds_id: str, root: Path, env: Any, kept: list[RecordedEpisode], facts: dict[str, Any]) -> Any:
    from r2wrap import __version__

    # A RecordedEpisode's fields are EpisodeBuffer's arguments, by name (all but the episode's id).
    buffers = [minari.data_collector.EpisodeBuffer(id=i, **vars(ep)) for i, ep in enumerate(kept)]
    task = env.unwrapped.task
    success_rate = facts["successes"] / facts["attempts"]
    description, algorithm = _provenance(task, env, len(kept), facts)
    with _minari_root(root), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*author_email.*")
        dataset = minari.create_dataset_from_buffers(
            dataset_id=ds_id,
            buffer=buffers,
            env=env,
            eval_env=env.spec,
            algorithm_name=algorithm,
            author="r2wrap",
            code_permalink=CODE_PERMALINK.format(version=__version__),
            description=description,
            requirements=_requirements(task.split("/", 1)[0]),
        )
        dataset.storage.update_metadata(
            {
                "task": task,
                "success_reward": float(env.success_reward),
                "expert_success_rate": round(success_rate, 6),
                "expert_attempts": int(facts["attempts"]),
                "expert_successes": int(facts["successes"]),
                "episode_limit": int(episode_limit(task)),
                "seed": int(facts["seed"]),
                "noise": float(facts["noise"]),
                "only_successful": not facts["keep_failed"],
                "info_keys": list(INFO_KEYS),
                "content_sha256": content_digest(kept),
                **({"expert_version": int(facts["version"])} if facts.get("version") else {}),
            }
        )
    return dataset


def _provenance(task: str, env: Any, n: int, facts: dict[str, Any]) -> tuple[str, str]:
    """The dataset's description and ``algorithm_name``, by suite."""
    noise_txt = f" with Gaussian action noise (std {facts['noise']})" if facts["noise"] else ""
    kept_txt = (
        f"{n} episodes from seed {facts['seed']}; "
        f"{'all attempts kept' if facts['keep_failed'] else 'only successful episodes kept'}; the expert "
        f"succeeded in {facts['successes']} of {facts['attempts']} attempts. Built by r2wrap.datasets.build_dataset."
    )
    limit = env.spec.max_episode_steps
    if task.startswith("metaworld/"):
        expert_version = int(facts.get("version") or 0)
        policy = type(Expert(task, version=expert_version).policy)
        source = f"r2wrap's {policy.__name__}" if expert_version else "Meta-World's scripted policy"
        description = (
            f"Meta-World 3.1.1 {task.removeprefix('metaworld/')} in R² form (sparse reward "
            f"{env.success_reward:g} on success, the episode ends on success, {limit}-step limit, "
            f"goal resampled every episode), recorded from {source}{noise_txt}, actions "
            f"clipped to [-1, 1]. {kept_txt}"
        )
        # version 0 keeps the name its datasets were built with (metaworld.policies re-exports it)
        own = f"{policy.__module__}.{policy.__qualname__}"
        return description, own if expert_version else f"metaworld.policies.{policy.__name__}"
    expert = for_task(task)
    plan = getattr(expert, "plan", expert)
    algorithm = f"{plan.__module__}.{getattr(plan, '__qualname__', type(plan).__name__)}"
    if task.startswith("pybullet/"):
        description = (
            f"PyBullet {importlib_metadata.version('pybullet')} {task.removeprefix('pybullet/')} (a Franka Panda; "
            f"r2wrap's rebuild of the RLBench task) in R² form (sparse reward {env.success_reward:g} on success, "
            f"the episode ends on success, {limit}-step limit, objects placed anew every episode), recorded from "
            f"r2wrap's waypoint expert {algorithm}{noise_txt}, actions clipped to [-1, 1]. {kept_txt}"
        )
        return description, algorithm
    try:
        version = importlib_metadata.version("gymnasium-robotics")
    except importlib_metadata.PackageNotFoundError:
        version = "?"
    description = (
        f"Gymnasium-Robotics {version} {task.removeprefix('robotics/')} in R² form (sparse reward "
        f"{env.success_reward:g} on success, the episode ends on success, {limit}-step limit, new goal and "
        f"object position every episode, Dict observations observation/achieved_goal/desired_goal), recorded "
        f"from r2wrap's scripted expert {algorithm}{noise_txt}, actions clipped to [-1, 1]. {kept_txt}"
    )
    return description, algorithm
