"""A dataset whose arrays were changed is refused on load (content digest), unless ``verify=False``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from r2wrap.datasets import load, to_transitions
from r2wrap.datasets.location import REPO_DATASETS
from r2wrap.errors import CorruptDatasetError, R2Error

minari = pytest.importorskip("minari")
h5py = pytest.importorskip("h5py")

REACH = "r2wrap/metaworld-reach-v3/expert-v0"


def _copy(root: Path) -> Path:
    shutil.copytree(REPO_DATASETS / REACH, root / REACH)
    return root / REACH / "data" / "main_data.hdf5"


def _flip_observation_bytes(h5: Path, episode: int = 3, n: int = 39) -> None:
    """Flip ``n`` bytes inside one episode's stored observations, leaving the HDF5 structure readable.

    The raw bytes of the (uncompressed) array are found in the file, so the flip hits data, not the
    file's index: exactly the damage that loaded silently before the digest check.
    """
    with h5py.File(h5, "r") as f:
        raw = np.ascontiguousarray(f[f"episode_{episode}/observations"][()]).tobytes()
    data = bytearray(h5.read_bytes())
    start = data.find(raw)
    assert start > 0 and data.find(raw, start + 1) == -1, "the observations' bytes should occur once"
    for i in range(n):
        data[start + 5 + 13 * i] ^= 0xFF
    h5.write_bytes(bytes(data))


def test_flipped_bytes_are_refused_on_load(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    _flip_observation_bytes(h5)
    with pytest.raises(CorruptDatasetError, match=r"main_data\.hdf5") as info:
        load(REACH)
    message = str(info.value)
    assert str(h5) in message and "content_sha256" in message and "metadata.json" in message
    assert isinstance(info.value, R2Error)


def test_flipped_bytes_are_refused_by_to_transitions(r2_minari_path: Path) -> None:
    # A dataset opened without the check (or with Minari's own loader) is still checked when converted.
    h5 = _copy(r2_minari_path)
    _flip_observation_bytes(h5)
    dataset = load(REACH, verify=False)
    with pytest.raises(CorruptDatasetError, match=r"main_data\.hdf5"):
        to_transitions(dataset, gamma=0.99)
    with pytest.raises(CorruptDatasetError, match=r"main_data\.hdf5"):
        to_transitions(minari.MinariDataset(str(h5.parent)), gamma=0.99)


def test_verify_false_loads_the_changed_arrays(r2_minari_path: Path) -> None:
    h5 = _copy(r2_minari_path)
    intact = to_transitions(load(REACH), gamma=0.99)
    _flip_observation_bytes(h5)
    changed = to_transitions(load(REACH, verify=False), gamma=0.99, verify=False)
    assert changed.observations.shape == intact.observations.shape
    assert not np.array_equal(changed.observations, intact.observations, equal_nan=True)
    np.testing.assert_array_equal(changed.actions, intact.actions)


def test_intact_copy_and_shipped_load(r2_minari_path: Path) -> None:
    _copy(r2_minari_path)
    ds = load(REACH)
    assert ds.total_episodes == 100
    assert len(to_transitions(ds, gamma=0.99).lengths) == 100


def test_a_filtered_dataset_is_not_mistaken_for_a_corrupt_one() -> None:
    # The digest covers the whole dataset; a subset of its episodes has another digest and is fine.
    ds = load(REACH).filter_episodes(lambda ep: len(ep.rewards) < 40)
    assert 0 < ds.total_episodes < 100
    assert len(to_transitions(ds, gamma=0.99).lengths) == ds.total_episodes


def test_dataset_without_digest_loads(r2_minari_path: Path) -> None:
    # Datasets built elsewhere carry no content_sha256: nothing to check, no error.
    meta_path = _copy(r2_minari_path).parent / "metadata.json"
    meta = json.loads(meta_path.read_text())
    del meta["content_sha256"]
    meta_path.write_text(json.dumps(meta))
    assert load(REACH).total_episodes == 100


@pytest.mark.parametrize("verify", [1, "yes", None])
def test_verify_must_be_a_bool(verify: object) -> None:
    from r2wrap.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="`verify` should be True or False"):
        load(REACH, verify=verify)  # type: ignore[arg-type]
