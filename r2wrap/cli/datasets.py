"""``r2wrap datasets build|list|show|verify``: the expert datasets from the command line."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

__all__ = ["add_parser"]


def _build(args: argparse.Namespace) -> int:
    import warnings

    from r2wrap.datasets import build_dataset

    warnings.filterwarnings("ignore", message="Constant")  # metaworld.policies warns on every import
    ds = build_dataset(
        args.task,
        episodes=args.episodes,
        seed=args.seed,
        noise=args.noise,
        version=args.expert_version,
        out=args.out,
        keep_failed=args.keep_failed,
        overwrite=args.force,
        progress=not args.no_progress,
    )
    meta = ds.storage.metadata
    print(
        f"wrote {meta['dataset_id']} to {ds.storage.data_path.parent}: {ds.total_episodes} episodes, "
        f"{ds.total_steps} steps, expert success rate {meta['expert_success_rate']:.3f} "
        f"({meta['expert_successes']}/{meta['expert_attempts']})"
    )
    return 0


def _list(args: argparse.Namespace) -> int:
    from r2wrap.datasets import SHIPPED, list_dataset_ids
    from r2wrap.datasets.load import build_command
    from r2wrap.datasets.location import in_clone, search_locations

    found = list_dataset_ids()
    print("search order (the first that has an id wins):")
    for i, loc in enumerate(search_locations(), 1):
        print(f"  {i}. {loc.describe()}")
    for ds_id, folder in found.items():
        print(f"{ds_id}  {folder}")
    missing = [ds_id for ds_id in SHIPPED if ds_id not in found]
    for ds_id in missing:
        print(f"{ds_id}  (shipped, not found: `{build_command(ds_id)}` rebuilds it)")
    if missing:
        clone = " or `python datasets/build_all.py` in a clone" if in_clone() else ""
        print(f'{len(missing)} shipped dataset(s) not found: pip install "r2wrap[datasets]"{clone}')
    return 0


def _summary(ds: Any) -> dict[str, Any]:
    from r2wrap.datasets import iter_episodes

    lengths = np.array([len(ep.rewards) for ep in iter_episodes(ds)])
    meta = ds.storage.metadata
    return {
        "id": meta["dataset_id"],
        "path": str(ds.storage.data_path.parent),
        "episodes": ds.total_episodes,
        "steps": ds.total_steps,
        "mean length": f"{lengths.mean():.1f} (min {lengths.min()}, max {lengths.max()})",
        "expert success rate": meta.get("expert_success_rate"),
        "expert attempts": meta.get("expert_attempts"),
        "success reward": meta.get("success_reward"),
        "episode limit": meta.get("episode_limit"),
        "seed": meta.get("seed"),
        "noise": meta.get("noise"),
        "only successful": meta.get("only_successful"),
        "env": ds.spec.env_spec.id if ds.spec.env_spec else None,
        "observation space": ds.observation_space,
        "action space": ds.action_space,
        "algorithm": meta.get("algorithm_name"),
        "author": ", ".join(sorted(meta.get("author", []))),
        "code": meta.get("code_permalink"),
        "requirements": ", ".join(meta.get("requirements", [])),
        "size (MB)": meta.get("dataset_size"),
        "description": meta.get("description"),
    }


def _show(args: argparse.Namespace) -> int:
    from r2wrap.datasets import load

    for key, value in _summary(load(args.id)).items():
        print(f"{key + ':':21s}{value}")
    return 0


def _verify(args: argparse.Namespace) -> int:
    from r2wrap.datasets import verify

    checks = verify(args.id)
    for c in checks:
        mark = {True: "ok  ", False: "FAIL", None: "skip"}[c.ok]
        print(f"{mark}  {c.name}: {c.detail}")
    failed = [c for c in checks if c.ok is False]
    print(f"{args.id}: {'FAILED ' + str(len(failed)) + ' check(s)' if failed else 'verified'}")
    return 1 if failed else 0


def add_parser(subparsers: Any) -> None:
    """Add ``datasets`` and its sub-commands to the ``r2wrap`` parser."""
    parser = subparsers.add_parser("datasets", help="build, list, show and verify expert datasets (Minari)")
    sub = parser.add_subparsers(dest="datasets_command", required=True, metavar="{build,list,show,verify}")

    build = sub.add_parser("build", help="record the scripted expert of a task into a Minari dataset")
    build.add_argument("task", help='a task, e.g. "metaworld/reach-v3"')
    build.add_argument("--episodes", type=int, default=100, help="episodes in the dataset (default 100)")
    build.add_argument("--seed", type=int, default=0, help="seed of the build (default 0)")
    build.add_argument("--noise", type=float, default=0.0, help="std of Gaussian action noise (default 0)")
    build.add_argument(
        "--expert-version",
        type=int,
        default=0,
        help="which expert records, the id's version (default 0, the suite's; reach-v3 has 1, the fingers-aimed one)",
    )
    build.add_argument(
        "--out", default=None, help="datasets root (default: $MINARI_DATASETS_PATH, else ~/.minari/datasets)"
    )
    build.add_argument("--keep-failed", action="store_true", help="keep failed episodes too")
    build.add_argument("--force", action="store_true", help="replace an existing dataset of the same id")
    build.add_argument("--no-progress", action="store_true", help="no progress bar")
    build.set_defaults(func=_build)

    lst = sub.add_parser("list", help="list the datasets found and where")
    lst.set_defaults(func=_list)

    show = sub.add_parser("show", help="metadata, episodes, steps, expert success rate, mean length")
    show.add_argument("id", help='a dataset id, e.g. "r2wrap/metaworld-reach-v3/expert-v0"')
    show.set_defaults(func=_show)

    ver = sub.add_parser("verify", help="checksums, spaces against the env, success claims")
    ver.add_argument("id", help="a dataset id")
    ver.set_defaults(func=_verify)


if __name__ == "__main__":  # pragma: no cover
    from r2wrap.cli.main import main

    sys.exit(main(["datasets", *sys.argv[1:]]))
