#!/usr/bin/env python3
"""No function in core/ is longer than LIMIT lines (tests/lint.sh runs this).

Every core function is noexcept, so a definition is a line that ends in
`noexcept {` (or `) const noexcept {`); its length runs to the matching
closing brace. Lambdas are measured the same way. Usage:
    python3 tests/function_length.py 120 core
"""
import pathlib
import re
import sys

OPEN = re.compile(r"noexcept\s*(->\s*[^{]*)?\{\s*$")


def long_functions(path: pathlib.Path, limit: int):
    lines = path.read_text().split("\n")
    for i, line in enumerate(lines):
        if not OPEN.search(line) or line.lstrip().startswith("//"):
            continue
        depth = 0
        for j in range(i, len(lines)):
            depth += lines[j].count("{") - lines[j].count("}")
            if depth <= 0:
                break
        if j - i + 1 > limit:
            yield i + 1, j - i + 1, line.strip()


def main() -> int:
    limit, root = int(sys.argv[1]), pathlib.Path(sys.argv[2])
    found = 0
    for f in sorted(root.rglob("*.[ch]pp")):
        for line, n, text in long_functions(f, limit):
            print(f"function length: {f}:{line}: {n} lines (at most {limit}): {text[:70]}")
            found += 1
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
