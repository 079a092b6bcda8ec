"""The documentation's code blocks run as written, and print what the page shows.

Each page of ``docs/`` is one test: its ```python blocks run in order in one namespace (a page
reads top to bottom), and a ```text block right after a Python block is the output that block
must print. Its ```bash blocks run line by line in a scratch folder that sees the repository's
``benchmarks/``, ``datasets/`` and ``examples/``; ``r2wrap ...`` and ``python script.py ...`` run
in the test's process (their imports are loaded once for all pages), anything else as a
subprocess. An HTML comment on the line before a block adjusts it:

- ``<!-- docs-test: skip (why) -->``: not run (an install, a cluster, a run of many minutes);
- ``<!-- docs-test: --steps 30 --eval-episodes 1 -->``: each ``--flag value`` replaces that flag's
  value wherever the block has it, so a training command runs on a tiny budget;
- ``<!-- docs-test: file grid.yaml steps=30 -->`` (any block, a YAML one say): the block is written to
  ``grid.yaml`` in the scratch folder for the shell blocks after it, each ``key=value`` replacing the
  value of that top-level key.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import runpy
import shlex
import subprocess
import sys
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# Every Markdown file of docs/ is a page (TORCHRL.md too: guides/torchrl.md includes it), and so is the README.
PAGES = [*sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts), ROOT / "README.md"]
SHELLS = {"bash", "sh", "shell", "console"}
FENCE = re.compile(r"^(?P<fence>`{3,})(?P<info>[^`]*)$")
ANNOTATION = re.compile(r"^<!--\s*docs-test:\s*(?P<what>.*?)\s*-->$")


@dataclass
class Block:
    """One fenced code block of a page."""

    lang: str
    code: str
    line: int  # 1-based line of the opening fence
    annotation: str = ""
    output: str | None = None  # the ```text block that follows a Python block


def blocks(path: Path) -> list[Block]:
    """The fenced blocks of a Markdown page at the top level (MyST directives such as ```{toctree} left out)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i, previous = 0, ""
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            if lines[i].strip():
                previous = lines[i].strip()
            i += 1
            continue
        fence, info = match["fence"], match["info"].strip()
        end = next((j for j in range(i + 1, len(lines)) if lines[j].rstrip() == fence), len(lines))
        note = ANNOTATION.match(previous)
        lang = info.split()[0] if info else ""
        block = Block(lang, "\n".join(lines[i + 1 : end]), i + 1, note["what"] if note else "")
        follows_python = bool(out) and out[-1].lang == "python" and out[-1].output is None and previous == "```"
        if block.lang == "text" and follows_python:
            out[-1].output = block.code
        elif not block.lang.startswith("{"):
            out.append(block)
        previous = lines[end] if end < len(lines) else ""
        i = end + 1
    return out


def _normalized(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.strip("\n").splitlines())


def run_python(path: Path, page: list[Block]) -> None:
    from r2wrap.errors import UndiscountedBoundWarning

    namespace: dict[str, object] = {"__name__": "__docs__"}
    for block in page:
        if block.lang != "python" or block.annotation.startswith("skip"):
            continue
        printed = io.StringIO()
        where = f"{path.relative_to(ROOT)}:{block.line}"
        with contextlib.redirect_stdout(printed), warnings.catch_warnings():
            # a page's example must not lean on a default it would warn about
            warnings.simplefilter("error", UndiscountedBoundWarning)
            # nor on a path r2wrap has moved
            warnings.filterwarnings("error", message=r"r2wrap\..* is deprecated", category=DeprecationWarning)
            exec(compile(block.code, where, "exec"), namespace)
        if block.output is not None:
            assert _normalized(printed.getvalue()) == _normalized(block.output), f"{where} printed otherwise"


def _with_options(code: str, annotation: str) -> str:
    """Replace the value of each ``--flag value`` of the annotation where the block sets that flag.

    A flag the block never sets is refused: the budget it was meant to shrink would run in full.
    """
    for flag, value in re.findall(r"(--[\w-]+)\s+(\S+)", annotation):
        code, found = re.subn(rf"{re.escape(flag)}[ =]\S+", f"{flag} {value}", code)
        assert found, f"the annotation sets {flag}, which no command of the block has:\n{code}"
    return code


def _with_keys(code: str, annotation: str) -> str:
    """Replace the value of each top-level ``key: value`` line for the annotation's ``key=value``."""
    for key, value in re.findall(r"(?<!\S)(\w+)=(\S+)", annotation):
        code = re.sub(rf"(?m)^{re.escape(key)}:[^\n#]*", f"{key}: {value} ", code)
    return code


def commands(code: str) -> list[list[str]]:
    """The commands of a shell block: ``\\`` continuations joined, comments dropped, one argv a line."""
    joined = re.sub(r"\\\n\s*", " ", code)
    return [argv for line in joined.splitlines() if (argv := shlex.split(line, comments=True))]


def run_command(argv: list[str], where: str) -> None:
    """Run one command; ``r2wrap`` and ``python script.py`` in this process, which has their imports already."""
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
            if argv[0] == "r2wrap":
                from r2wrap.cli.main import main

                status = main(argv[1:])
            elif argv[0] == "python" and argv[1].endswith(".py"):
                with _argv(argv[1:]):
                    runpy.run_path(argv[1], run_name="__main__")
                status = 0
            else:
                done = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
                printed.write(done.stdout + done.stderr)
                status = done.returncode
    except SystemExit as exc:  # argparse, and scripts that end with sys.exit
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    assert status == 0, f"{where}: `{shlex.join(argv)}` exited with {status}:\n{printed.getvalue()[-4000:]}"


@contextlib.contextmanager
def _argv(argv: list[str]) -> Iterator[None]:
    saved = sys.argv
    sys.argv = argv
    try:
        yield
    finally:
        sys.argv = saved


def run_shell(path: Path, page: list[Block], workdir: Path) -> None:
    for block in page:
        if block.annotation.startswith("file "):
            name = block.annotation.split()[1]
            (workdir / name).write_text(_with_keys(block.code, block.annotation) + "\n", encoding="utf-8")
            continue
        if block.lang not in SHELLS or block.annotation.startswith("skip"):
            continue
        for argv in commands(_with_options(block.code, block.annotation)):
            run_command(argv, f"{path.relative_to(ROOT)}:{block.line}")


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A scratch folder that sees the repository's data and scripts, so runs write nowhere else."""
    for name in ("benchmarks", "datasets", "examples"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "minari-datasets").mkdir()
    return tmp_path


@pytest.fixture
def one_thread() -> Iterator[None]:
    """Small nets train fastest on one torch thread, and the suite shares its cores."""
    torch = pytest.importorskip("torch")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_pages_are_found() -> None:
    assert DOCS / "index.md" in PAGES and len(PAGES) > 10


def test_blocks_reads_fences_annotations_and_outputs(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "Text.\n\n```python\nprint(1)\n```\n\n```text\n1\n```\n\n<!-- docs-test: skip (an install) -->\n"
        "```bash\npip install x\n```\n\n```{toctree}\nindex\n```\n\n```python\nx = 2\n```\n",
        encoding="utf-8",
    )
    found = blocks(page)
    assert [(b.lang, b.code, b.output) for b in found] == [("python", "print(1)", "1"), ("bash", "pip install x", None),
                                                           ("python", "x = 2", None)]  # fmt: skip
    assert found[1].annotation == "skip (an install)" and found[0].line == 3
    assert _with_options("r2wrap train T --steps 4000 --seed 0", "--steps 30") == "r2wrap train T --steps 30 --seed 0"
    assert commands("# a comment\nr2wrap train T \\\n    --steps 3  # why\nls 'a b'\n") == [
        ["r2wrap", "train", "T", "--steps", "3"],
        ["ls", "a b"],
    ]
    grid = "tasks: [a, b]  # two\nsteps: 10000\nset: {steps: 5}\n"
    assert _with_keys(grid, "file g.yaml tasks=[a] steps=30") == "tasks: [a] # two\nsteps: 30 \nset: {steps: 5}\n"


@pytest.mark.parametrize("path", PAGES, ids=lambda p: str(p.relative_to(DOCS if DOCS in p.parents else ROOT)))
def test_page_blocks_run(path: Path, workdir: Path, one_thread: None, monkeypatch: pytest.MonkeyPatch) -> None:
    page = blocks(path)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(workdir / "minari-datasets"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    monkeypatch.chdir(workdir)
    run_python(path, page)
    run_shell(path, page, workdir)
