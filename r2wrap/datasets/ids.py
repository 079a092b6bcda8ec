"""Dataset ids: ``r2wrap/<suite>-<task>/expert[-noise<σ>]-v0`` (``r2wrap/metaworld-reach-v3/expert-v0``)."""

from __future__ import annotations

import re

from r2wrap._validate import check_number
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks.registry import resolve_task

__all__ = ["SHIPPED", "dataset_id", "dataset_version", "parse_dataset_id"]

#: The datasets committed in the repository's ``datasets/`` folder (100 episodes each, seed 0).
SHIPPED: tuple[str, ...] = (
    "r2wrap/metaworld-reach-v3/expert-v0",
    "r2wrap/metaworld-reach-v3/expert-v1",
    "r2wrap/metaworld-button-press-v3/expert-v0",
    "r2wrap/metaworld-drawer-close-v3/expert-v0",
    "r2wrap/metaworld-sweep-into-v3/expert-v0",
    "r2wrap/pybullet-reach-target-v0/expert-v0",
    "r2wrap/pybullet-push-button-v0/expert-v0",
    "r2wrap/pybullet-flip-switch-v0/expert-v0",
    "r2wrap/pybullet-slide-block-v0/expert-v0",
)

_ID_RE = re.compile(
    r"r2wrap/(?P<suite>[a-z]+)-(?P<task>[A-Za-z0-9-]+-v\d+)/expert(?:-noise(?P<noise>[0-9p]+))?-v(?P<version>\d+)"
)


def _noise_tag(noise: float) -> str:
    # Minari ids allow no "." (its DATASET_NAME_RE is [-_\w]+), so 0.1 is written 0p1.
    return f"{noise:g}".replace(".", "p")


def dataset_id(task: str, noise: float = 0.0, version: int = 0) -> str:
    """The Minari id of the expert dataset of ``task`` with action noise ``noise``.

    Note:
        The id is ``r2wrap/<suite>-<task>/expert[-noise<σ>]-v<version>``: the task's suite prefix and
        name joined by a dash, since Minari's dataset name is the part after the last slash.

    Example:
        >>> dataset_id("metaworld/reach-v3")
        'r2wrap/metaworld-reach-v3/expert-v0'
        >>> dataset_id("reach-v3", noise=0.1)
        'r2wrap/metaworld-reach-v3/expert-noise0p1-v0'
        >>> dataset_id("robotics/FetchPush-v4")
        'r2wrap/robotics-FetchPush-v4/expert-v0'

    Raises:
        InvalidParameterError: an unknown task or a negative noise.
    """
    suite, name = resolve_task(task).split("/", 1)
    sigma = check_number("noise", noise)
    tag = f"-noise{_noise_tag(sigma)}" if sigma > 0 else ""
    return f"r2wrap/{suite}-{name}/expert{tag}-v{int(version)}"


def _match(dataset_id: str) -> re.Match[str]:
    match = _ID_RE.fullmatch(str(dataset_id))
    if match is None:
        raise InvalidParameterError(
            f"{dataset_id!r} is not an r2wrap dataset id (r2wrap/<suite>-<task>/expert[-noise<σ>]-v<version>); "
            f"shipped: {', '.join(SHIPPED)}"
        )
    return match


def parse_dataset_id(dataset_id: str) -> tuple[str, float]:
    """The task and noise of an r2wrap dataset id.

    Example:
        >>> parse_dataset_id("r2wrap/metaworld-reach-v3/expert-noise0p1-v0")
        ('metaworld/reach-v3', 0.1)
        >>> parse_dataset_id("r2wrap/robotics-FetchPush-v4/expert-v0")
        ('robotics/FetchPush-v4', 0.0)

    Raises:
        InvalidParameterError: not an r2wrap dataset id.
    """
    match = _match(dataset_id)
    task = resolve_task(f"{match['suite']}/{match['task']}")
    noise = float(match["noise"].replace("p", ".")) if match["noise"] else 0.0
    return task, noise


def dataset_version(dataset_id: str) -> int:
    """The version of an r2wrap dataset id: which expert recorded it (see ``r2wrap.experts.EXPERT_VERSIONS``).

    Example:
        >>> dataset_version("r2wrap/metaworld-reach-v3/expert-v1")
        1

    Raises:
        InvalidParameterError: not an r2wrap dataset id.
    """
    return int(_match(dataset_id)["version"])
