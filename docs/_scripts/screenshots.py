"""Render pages of the built site to PNG in headless Chromium, to look at them as a reader would.

    sphinx-build -W --keep-going -n -b html docs docs/_build/html      # or: make docs
    python docs/_scripts/screenshots.py                                 # -> docs/_build/screenshots/*.png

Chromium comes from the system (``apt-get install -y chromium``); ``--chromium PATH`` names another
binary. The pages default to the index, one guide, one concept page and one API page; ``--page``
(repeatable) picks others, by their path under the HTML folder. The PNGs are for looking at, not for
the repository.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
HTML = DOCS / "_build" / "html"
OUT = DOCS / "_build" / "screenshots"
PAGES = ("index.html", "guides/sb3.html", "concepts/bound.html", "api/core.html")
CHROMIUMS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium(given: str | None) -> str:
    """The Chromium binary to run: ``given``, else the first of :data:`CHROMIUMS` on the PATH."""
    for name in (given,) if given else CHROMIUMS:
        path = shutil.which(name)
        if path:
            return path
    raise SystemExit(f"no Chromium found ({', '.join(CHROMIUMS)}); install one: apt-get install -y chromium")


def screenshot(chromium: str, page: Path, out: Path, width: int, height: int) -> None:
    """One full-window screenshot of ``page`` (a local HTML file) into ``out``."""
    command = [
        chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
        f"--window-size={width},{height}", f"--screenshot={out}", page.resolve().as_uri(),
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    if done.returncode != 0 or not out.exists():
        raise SystemExit(f"Chromium failed on {page}: {done.stderr[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--html", type=Path, default=HTML, help="the built site (default docs/_build/html)")
    parser.add_argument("--out", type=Path, default=OUT, help="where the PNGs go (default docs/_build/screenshots)")
    parser.add_argument("--page", action="append", help=f"a page under the site (default: {', '.join(PAGES)})")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=1600)
    parser.add_argument("--chromium", help="the Chromium binary (default: the first found on the PATH)")
    args = parser.parse_args(argv)
    chromium = find_chromium(args.chromium)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.page or PAGES:
        page = args.html / name
        if not page.exists():
            raise SystemExit(f"{page} does not exist: build the site first (make docs)")
        out = args.out / (name.removesuffix(".html").replace("/", "-") + ".png")
        screenshot(chromium, page, out, args.width, args.height)
        print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
