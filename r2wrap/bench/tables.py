"""Markdown tables: the one writer of every table r2wrap prints or commits (pages, reports, ``compare``).

Note:
    A header row, a ``|---|`` rule and one row a record, cells left as given (no padding), so a
    table's diff in git shows the cells that changed and nothing else. pandas'
    ``DataFrame.to_markdown`` (through ``tabulate``) pads every column to its widest cell instead.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["markdown_rows", "markdown_table"]


def markdown_rows(rows: Iterable[Sequence[object]]) -> list[str]:
    """Each row as ``| a | b |``, cells written with ``str``.

    Example:
        >>> markdown_rows([("r2", 0.9), ("sac", 0.1)])
        ['| r2 | 0.9 |', '| sac | 0.1 |']
    """
    return ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]] = ()) -> str:
    """A Markdown table: ``header``, the rule, then ``rows`` (each as long as the header).

    Example:
        >>> print(markdown_table(["method", "final"], [["r2", "0.90"], ["sac", "0.10"]]))
        | method | final |
        |---|---|
        | r2 | 0.90 |
        | sac | 0.10 |
    """
    return "\n".join([*markdown_rows([header]), "|" + "---|" * len(header), *markdown_rows(rows)])
