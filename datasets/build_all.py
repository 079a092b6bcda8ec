"""Rebuild the shipped datasets (100 episodes each, seed 0) and their SHA256SUMS.

    .venv/bin/python datasets/build_all.py            # rewrite datasets/minari/ and its SHA256SUMS
    .venv/bin/python datasets/build_all.py --check    # rebuild into a temp folder, compare bytes
    .venv/bin/python datasets/build_all.py --check --suite pybullet   # only the PyBullet ones

The shipped datasets are ``r2wrap.datasets.SHIPPED``: four Meta-World and four PyBullet tasks.
``--check`` prints, for each file, whether the rebuilt bytes equal the ones in SHA256SUMS.
``--suite`` limits either mode to one suite's datasets (SHA256SUMS still lists them all).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

from r2wrap.datasets import SHIPPED, build_dataset, dataset_version, parse_dataset_id
from r2wrap.datasets.digest import episode_differences, file_sha256, read_checksums, write_checksums
from r2wrap.datasets.load import iter_episodes, open_checked

#: The Minari root of the shipped datasets (a subfolder: see r2wrap/datasets/location.py for why).
ROOT = Path(__file__).resolve().parent / "minari"


def selected(suite: str | None) -> list[str]:
    """The shipped ids of ``suite`` (all of them when None)."""
    return [i for i in SHIPPED if suite is None or parse_dataset_id(i)[0].startswith(f"{suite}/")]


def build(root: Path, ids: list[str], episodes: int, seed: int) -> None:
    for ds_id in ids:
        task, noise = parse_dataset_id(ds_id)
        build_dataset(
            task, episodes=episodes, seed=seed, noise=noise, version=dataset_version(ds_id), out=root, overwrite=True
        )


def check(ids: list[str], episodes: int, seed: int) -> int:
    """Rebuild ``ids`` into a temporary folder: byte-for-byte against SHA256SUMS, else episode by episode.

    A dataset whose files differ but whose episodes match (``episode_differences``: the arrays bit for bit,
    the logged float infos to 1e-12, which is how a CPU without AVX-512 rebuilds them) counts as reproduced.
    """
    want = {rel: digest for rel, digest in read_checksums(ROOT).items() if rel.split("/data/")[0] in ids}
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        build(root, ids, episodes, seed)
        for ds_id in ids:
            rels = [rel for rel in want if rel.startswith(f"{ds_id}/")]
            if not rels:
                print(f"NOT IN SHA256SUMS  {ds_id}")
                bad += 1
                continue
            if all((root / rel).is_file() and file_sha256(root / rel) == want[rel] for rel in rels):
                print(f"same bytes     {ds_id}")
                continue
            differ = episode_differences(
                iter_episodes(open_checked(root / ds_id)), iter_episodes(open_checked(ROOT / ds_id))
            )
            print(f"same episodes  {ds_id} (other bytes)" if not differ else f"DIFFERENT      {ds_id}: {differ[:3]}")
            bad += bool(differ)
    print("reproduced" if not bad else f"{bad} dataset(s) differ")
    return 1 if bad else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--check", action="store_true", help="rebuild into a temp folder and compare")
    parser.add_argument("--suite", choices=sorted({parse_dataset_id(i)[0].split("/")[0] for i in SHIPPED}))
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="Constant")  # Meta-World's policies warn on import
    ids = selected(args.suite)
    if args.check:
        return check(ids, args.episodes, args.seed)
    build(ROOT, ids, args.episodes, args.seed)
    print(f"wrote {write_checksums(ROOT, SHIPPED)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
