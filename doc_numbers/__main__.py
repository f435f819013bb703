"""`python -m doc_numbers`: rewrite every generated block of README.md and docs/*.md from its
artifact; `--check`: change nothing, list the blocks that differ, exit 1 if any does."""

from __future__ import annotations

import argparse
import sys

from doc_numbers.documents import stale, write


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="report stale blocks, write nothing")
    args = parser.parse_args()
    if args.check:
        found = stale()
        for item in found:
            print(f"stale: {item.block}", file=sys.stderr)
        sys.exit(1 if found else 0)
    for block in write():
        print(f"rewrote {block}")


if __name__ == "__main__":
    main()
