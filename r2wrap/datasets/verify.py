"""``verify``: checksums, spaces against the env, and the success claims of a dataset."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap.datasets.convert import episode_success
from r2wrap.datasets.digest import content_digest, file_sha256, read_checksums
from r2wrap.datasets.load import iter_episodes, not_found_error, open_checked
from r2wrap.datasets.location import dataset_dir
from r2wrap.datasets.spaces import check_spaces
from r2wrap.errors import R2Error

__all__ = ["Check", "verify"]


@dataclass(frozen=True)
class Check:
    """One verification: its name, whether it passed (None: not applicable) and what was found."""

    name: str
    ok: bool | None
    detail: str


def _file_checks(folder: Path, root: Path, ds_id: str) -> list[Check]:
    sums = read_checksums(root)
    checks = []
    for f in sorted((folder / "data").iterdir()):
        rel = f.relative_to(root).as_posix()
        if rel not in sums:
            checks.append(Check(f"sha256 {f.name}", None, f"no entry for {rel} in {root / 'SHA256SUMS'}"))
            continue
        got = file_sha256(f)
        ok = got == sums[rel]
        detail = "matches SHA256SUMS" if ok else f"is {got[:16]}..., SHA256SUMS says {sums[rel][:16]}..."
        checks.append(Check(f"sha256 {f.name}", ok, detail))
    return checks


def _episode_checks(dataset: Any, episodes: list[Any]) -> list[Check]:
    meta = dataset.storage.metadata
    reward = float(meta.get("success_reward", 100.0))
    limit = meta.get("episode_limit")
    lengths = np.array([len(ep.rewards) for ep in episodes])
    success = np.array([episode_success(ep) for ep in episodes])
    bad = []
    for i, ep in enumerate(episodes):
        rewards, terms, truncs = np.asarray(ep.rewards), np.asarray(ep.terminations), np.asarray(ep.truncations)
        if success[i] and not (terms[-1] and rewards[-1] == reward and (rewards[:-1] == 0).all()):
            bad.append(f"episode {i} claims success but does not end with termination and reward {reward:g} alone")
        if not success[i] and (terms[-1] or not truncs[-1]):
            bad.append(f"episode {i} failed but does not end in a truncation")
        if (terms[:-1] | truncs[:-1]).any():
            bad.append(f"episode {i} ends before its last step")
        if limit is not None and len(rewards) > int(limit):
            bad.append(f"episode {i} has {len(rewards)} steps, above the limit {limit}")
    checks = [Check("episodes", not bad, "; ".join(bad[:3]) if bad else f"{len(episodes)} episodes well formed")]
    if meta.get("only_successful"):
        n_fail = int((~success).sum())
        checks.append(Check("all successful", n_fail == 0, f"{n_fail} of {len(episodes)} episodes failed"))
    total = int(lengths.sum())
    checks.append(
        Check("total steps", total == dataset.total_steps, f"{total} steps, metadata says {dataset.total_steps}")
    )
    want = meta.get("content_sha256")
    if want is None:
        checks.append(Check("content sha256", None, "no content_sha256 in the metadata"))
    else:
        got = content_digest(episodes)
        checks.append(
            Check("content sha256", got == want, "arrays match the metadata" if got == want else f"is {got[:16]}...")
        )
    return checks


def verify(dataset_id: str) -> list[Check]:
    """Verify a dataset: file checksums, content digest, spaces against the env, success claims.

    Note:
        File checksums come from ``SHA256SUMS`` in the root the dataset was found in (the shipped
        datasets have one); the content digest (``content_sha256`` in the metadata) covers the arrays
        themselves, so it still holds where an HDF5 library writes the same data to different bytes.
        The env is ``recover_environment()``, which also proves the env spec can be rebuilt.

    Example:
        >>> checks = verify("r2wrap/metaworld-reach-v3/expert-v0")
        >>> [c.name for c in checks if not c.ok]
        []
        >>> [c.name for c in checks][:3]
        ['sha256 main_data.hdf5', 'sha256 metadata.json', 'episodes']

    Returns:
        The checks; a dataset is sound when none has ``ok`` False.

    Raises:
        InvalidParameterError: an unknown id.
        CorruptDatasetError: an unreadable file.
    """
    folder = dataset_dir(dataset_id)
    if folder is None:
        raise not_found_error(dataset_id)
    root = folder.parents[len(Path(dataset_id).parts) - 1]
    checks = _file_checks(folder, root, dataset_id)
    dataset = open_checked(folder)
    episodes = list(iter_episodes(dataset))
    checks += _episode_checks(dataset, episodes)
    try:
        env = dataset.recover_environment()
        check_spaces(dataset, env)
        checks.append(Check("spaces", True, f"match {env.spec.id if env.spec else env}"))
        env.close()
    except R2Error as exc:
        checks.append(Check("spaces", False, str(exc)))
    except Exception as exc:  # an env that cannot be rebuilt is a verification failure, not a crash
        checks.append(Check("spaces", False, f"recover_environment() failed: {type(exc).__name__}: {exc}"))
    return checks
