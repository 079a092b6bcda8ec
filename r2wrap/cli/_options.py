"""The command-line options that several sub-commands share, each defined once.

``r2wrap train`` and ``r2wrap compare`` hand their evaluation and ``--set`` options on to the same
:class:`~r2wrap.training.TrainConfig`, and ``r2wrap train`` and ``r2wrap check`` read an env's
success the same way, so they spell these options, and their defaults in the help, alike.
"""

from __future__ import annotations

import argparse

__all__ = ["add_assignments", "add_evaluation", "add_success_key"]

# Not given, an evaluation option is None and TrainConfig's default holds (the help says which).
_EVAL_HELP = {
    "--eval-every": "steps between evaluations (default 2500)",
    "--eval-episodes": "episodes per evaluation (default 50)",
}


def add_assignments(parser: argparse.ArgumentParser, flag: str, dest: str, help: str) -> None:
    """A repeatable ``KEY=VALUE`` option, gathered in order into the list ``args.<dest>``."""
    parser.add_argument(flag, dest=dest, action="append", default=[], metavar="KEY=VALUE", help=help)


def add_evaluation(parser: argparse.ArgumentParser) -> None:
    """``--eval-every`` and ``--eval-episodes`` (None when not given: the config's default holds)."""
    for flag, help in _EVAL_HELP.items():
        parser.add_argument(flag, type=int, help=help)


def add_success_key(parser: argparse.ArgumentParser) -> None:
    """``--success-key``: the info key that holds success, for an env that is not an r2wrap task."""
    parser.add_argument(
        "--success-key",
        metavar="KEY",
        help="your env's info key that holds success, when it is not is_success/success (a Gymnasium id or "
        "module:Class)",
    )
