"""`python -m neurocosim.components`: print the registry as a Markdown table; with `--doc FILE`
write it between the `<!-- components:begin -->` / `<!-- components:end -->` markers of FILE
(docs/architecture.md carries it; tests/test_registry.py fails when it is stale)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import load_components, markdown_table

BEGIN, END = "<!-- components:begin -->", "<!-- components:end -->"


def with_table(text: str, table: str) -> str:
    """text with the part between the markers replaced by table."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"the markers {BEGIN} / {END} are missing")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table}{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m neurocosim.components", description=__doc__)
    parser.add_argument("--doc", type=Path, help="Markdown file whose marked section to rewrite")
    parser.add_argument("--load", type=Path, action="append", default=[],
                        help="also load a registration module or component folder (repeatable)")
    args = parser.parse_args(argv)
    for path in args.load:
        load_components(path)
    table = markdown_table()
    if args.doc is None:
        sys.stdout.write(table)
        return 0
    try:
        args.doc.write_text(with_table(args.doc.read_text(), table))
    except (OSError, ValueError) as exc:
        print(f"error: {args.doc}: {exc}", file=sys.stderr)
        return 2
    print(f"wrote the component table into {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
