"""The task suites are laid out alike and read by the registry alone; the old import paths still work.

Each suite is a package ``r2wrap.tasks.<prefix>`` with ``names``, ``env`` and ``experts`` and a
:class:`~r2wrap.tasks.Suite` entry in its ``__init__`` (its expert included); the import contracts
of ``.importlinter`` (no circle, the suites independent, the layers) hold.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

from r2wrap.errors import InvalidParameterError
from r2wrap.tasks import EXPERT_VERSIONS, SUITES, Suite, for_task
from r2wrap.tasks.metaworld.names import metaworld_name

ROOT = Path(__file__).resolve().parents[1]
SIMULATORS = ("metaworld", "pybullet", "gymnasium_robotics", "mujoco")


def test_importing_the_tasks_imports_no_simulator() -> None:
    code = (
        "import sys, r2wrap.tasks\n"
        "r2wrap.tasks.for_task, r2wrap.tasks.SUITES['robotics'].expert\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(SIMULATORS)!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert {suite.simulator for suite in SUITES.values()} <= set(SIMULATORS)


@pytest.mark.parametrize("prefix", list(SUITES))
def test_every_suite_is_a_package_laid_out_alike(prefix: str) -> None:
    suite = SUITES[prefix]
    package = importlib.import_module(f"r2wrap.tasks.{prefix}")
    assert getattr(package, prefix.upper()) is suite and isinstance(suite, Suite)
    for part in ("names", "env", "experts"):
        importlib.import_module(f"r2wrap.tasks.{prefix}.{part}")
    module, _, attr = suite.entry_point.partition(":")
    assert getattr(importlib.import_module(module), attr).__module__ == f"r2wrap.tasks.{prefix}.env"
    assert suite.expert is not None and suite.expert.__module__ == f"r2wrap.tasks.{prefix}.experts"
    assert suite.requirement and suite.simulator


@pytest.mark.parametrize("prefix", list(SUITES))
def test_for_task_builds_the_expert_of_the_suites_entry(prefix: str) -> None:
    suite = SUITES[prefix]
    pytest.importorskip(suite.simulator)
    expert: Any = for_task(suite.tasks[0], noise=0.1, seed=3)
    assert type(expert) is suite.expert and expert.task == suite.tasks[0] and expert.noise == 0.1


def test_expert_versions_come_from_the_suites_entries() -> None:
    assert EXPERT_VERSIONS == {
        f"{s.prefix}/{name}": v for s in SUITES.values() for name, v in s.expert_versions.items()
    }
    assert set(EXPERT_VERSIONS["metaworld/reach-v3"]) == {1}
    with pytest.raises(InvalidParameterError, match="pybullet/push-button-v0 has no expert version 1; valid: 0"):
        for_task("pybullet/push-button-v0", version=1)


def test_a_suite_without_an_expert_is_refused_by_name() -> None:
    from r2wrap.tasks import registry

    bare = Suite("bare", {"a-v0": 5}, "r2wrap/Bare-", "r2wrap.tasks.pybullet.env:PyBulletTask", ())
    assert bare.expert is None and bare.expert_versions == {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(registry.SUITES, "bare", bare)
        mp.setattr(registry, "TASKS", (*registry.TASKS, "bare/a-v0"))
        with pytest.raises(InvalidParameterError, match="the bare/ suite has no scripted expert"):
            registry.for_task("bare/a-v0")


def test_meta_world_names_are_checked_within_the_suite() -> None:
    assert metaworld_name("metaworld/reach-v3") == metaworld_name("reach-v3") == "reach-v3"
    with pytest.raises(InvalidParameterError, match="unknown task 'metaworld/rech-v3'; closest: metaworld/reach-v3"):
        metaworld_name("metaworld/rech-v3")
    with pytest.raises(InvalidParameterError, match="'pybullet/push-button-v0' is not a Meta-World task"):
        metaworld_name("pybullet/push-button-v0")


def _new(path: str) -> Any:
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


# old path -> the name it hands on
MOVED = {
    "r2wrap.experts.for_task": "r2wrap.tasks.for_task",
    "r2wrap.experts.EXPERT_VERSIONS": "r2wrap.tasks.EXPERT_VERSIONS",
    "r2wrap.experts.Expert": "r2wrap.tasks.metaworld.experts.Expert",
    "r2wrap.experts.FingersReachPolicy": "r2wrap.tasks.metaworld.experts.FingersReachPolicy",
    "r2wrap.tasks.names.Suite": "r2wrap.tasks.Suite",
    "r2wrap.tasks.names.METAWORLD": "r2wrap.tasks.metaworld.METAWORLD",
    "r2wrap.tasks.names.METAWORLD_V3": "r2wrap.tasks.metaworld.METAWORLD_V3",
    "r2wrap.tasks.names.EPISODE_LIMITS": "r2wrap.tasks.metaworld.EPISODE_LIMITS",
    "r2wrap.tasks.names.metaworld_name": "r2wrap.tasks.metaworld.metaworld_name",
    "r2wrap.tasks.metaworld_env.GOAL": "r2wrap.tasks.metaworld.env.GOAL",
    "r2wrap.tasks.pybullet.names.PYBULLET": "r2wrap.tasks.pybullet.PYBULLET",
    "r2wrap.tasks.robotics.FetchTask": "r2wrap.tasks.robotics.env.FetchTask",
    "r2wrap.tasks.robotics_experts.FetchExpert": "r2wrap.tasks.robotics.experts.FetchExpert",
    "r2wrap.tasks.robotics_experts.PLANS": "r2wrap.tasks.robotics.experts.PLANS",
}


@pytest.mark.parametrize(("old", "new"), MOVED.items())
def test_an_old_import_path_warns_and_hands_on_the_same_object(old: str, new: str) -> None:
    module, _, name = old.rpartition(".")
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated; use {new}") as record:
        got = getattr(importlib.import_module(module), name)
    assert got is _new(new)
    assert record[0].filename == __file__  # it points at the line that used the old path
    with pytest.warns(DeprecationWarning, match=old):
        exec(f"from {module} import {name}", {})


def test_the_old_factories_table_names_each_suites_expert() -> None:
    import r2wrap.experts

    with pytest.warns(DeprecationWarning, match="FACTORIES is deprecated"):
        factories = r2wrap.experts.FACTORIES
    assert set(factories) == set(SUITES)
    for prefix, target in factories.items():
        module, _, attr = target.partition(":")
        assert getattr(importlib.import_module(module), attr) is SUITES[prefix].expert


def test_an_unknown_name_of_an_old_path_is_a_plain_attribute_error() -> None:
    import r2wrap.experts
    import r2wrap.tasks.robotics

    for module in (r2wrap.experts, r2wrap.tasks.robotics):
        with pytest.raises(AttributeError, match="has no attribute 'nope'"):
            module.nope  # noqa: B018


def test_recorded_entry_points_still_build_their_class() -> None:
    from r2wrap.tasks.metaworld.env import MetaWorldTask
    from r2wrap.tasks.robotics.env import FetchTask

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the shipped datasets name this one: no warning
        assert gym.envs.registration.load_env_creator("r2wrap.tasks.metaworld_env:MetaWorldTask") is MetaWorldTask
    with pytest.warns(DeprecationWarning, match="r2wrap.tasks.robotics.FetchTask"):
        assert gym.envs.registration.load_env_creator("r2wrap.tasks.robotics:FetchTask") is FetchTask


CONTRACTS = ("task-suites-independent", "tasks-layers", "no-circles", "package-layers")


@pytest.mark.parametrize("contract", CONTRACTS)
def test_import_contract_is_kept(contract: str) -> None:
    pytest.importorskip("importlinter", reason="import-linter is in the dev extra")
    config = ROOT / ".importlinter"
    assert f"[importlinter:contract:{contract}]" in config.read_text()
    # A process of its own: the linter's console takes over the streams that pytest captures.
    command = Path(sys.executable).parent / "lint-imports"
    args = [str(command), str(config), "--contract", contract, "--no-cache", "--no-logo"]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
