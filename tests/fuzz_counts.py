"""Count what the fuzz suite runs: hypothesis examples per test, and the bad inputs it tries.

Run: ``.venv/bin/python tests/fuzz_counts.py`` (add ``--json`` for machine-readable output).

It runs ``tests/test_fuzz_*.py`` once under pytest, reads each hypothesis test's statistics
(the examples that ran in every phase: passing + failing; "invalid" draws, rejected before the
test body ran, are not counted) and the ids of ``test_bad_input`` ("KIND | API"), and prints the
totals with the wall time.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
RAN = re.compile(r"(\d+) passing, (\d+) failing")


class Counter:
    """A pytest plugin object that collects the counts while the suite runs."""

    def __init__(self) -> None:
        self.examples: dict[str, int] = {}
        self.bad_inputs: list[tuple[str, str]] = []
        self.outcomes: dict[str, int] = {}

    def pytest_runtest_teardown(self, item: pytest.Item) -> None:
        stats = getattr(item, "hypothesis_statistics", None)
        if stats:
            self.examples[item.nodeid] = sum(int(p) + int(f) for p, f in RAN.findall(stats))
        callspec = getattr(item, "callspec", None)
        if item.name.startswith("test_bad_input[") and callspec is not None:
            case = callspec.params["case"]
            self.bad_inputs.append((case.kind, case.api))

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        if report.when == "call" or report.outcome != "passed":
            key = "xfailed" if hasattr(report, "wasxfail") else report.outcome
            self.outcomes[key] = self.outcomes.get(key, 0) + 1


def main(argv: list[str]) -> int:
    counter = Counter()
    files = sorted(str(p) for p in HERE.glob("test_fuzz_*.py"))
    start = time.perf_counter()
    code = pytest.main(["-q", "-p", "no:randomly", *files], plugins=[counter])
    wall = time.perf_counter() - start
    summary: dict[str, Any] = {
        "pytest_exit_code": int(code),
        "wall_seconds": round(wall, 1),
        "hypothesis_examples": sum(counter.examples.values()),
        "examples_per_test": counter.examples,
        "bad_input_cases": len(counter.bad_inputs),
        "bad_input_kinds": sorted({k for k, _ in counter.bad_inputs}),
        "bad_input_apis": len({a.split(" (")[0].split(".")[0] for _, a in counter.bad_inputs}),
        "outcomes": counter.outcomes,
    }
    if "--json" in argv:
        print(json.dumps(summary, indent=2))
    else:
        print(f"\nfuzz suite: {summary['wall_seconds']} s, pytest exit code {code}, outcomes {counter.outcomes}")
        for nodeid, n in counter.examples.items():
            print(f"  {n:5d} examples  {nodeid}")
        print(f"  {summary['hypothesis_examples']:5d} hypothesis examples in all")
        kinds = summary["bad_input_kinds"]
        print(
            f"  {summary['bad_input_cases']} bad-input cases of {len(kinds)} kinds "
            f"over {summary['bad_input_apis']} public entry points:"
        )
        for kind in kinds:
            print(f"    {sum(k == kind for k, _ in counter.bad_inputs):3d}  {kind}")
    return int(code)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
