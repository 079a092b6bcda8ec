"""Entry point of the ``r2wrap`` command: each sub-command lives in its own module.

A sub-command module ``r2wrap.cli.<name>`` defines ``add_parser(subparsers)``, which adds its
parser and sets ``func`` (``args -> int`` exit code) as a default.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from r2wrap._version import __version__
from r2wrap.errors import R2Error

SUBCOMMANDS = ("train", "compare", "bench", "datasets", "check")


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every sub-command that can be imported."""
    parser = argparse.ArgumentParser(prog="r2wrap", description="R² (Reward Relabelling) toolkit")
    parser.add_argument("--version", action="version", version=f"r2wrap {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{" + ",".join(SUBCOMMANDS) + "}")
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"r2wrap.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"r2wrap.cli.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; errors on user input print one line and exit with status 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except R2Error as exc:
        print(f"r2wrap {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
