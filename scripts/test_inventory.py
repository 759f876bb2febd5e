"""Print the "What is tested" table of docs/testing.md: every test file, what it covers (its docstring's
first line) and how many tests it holds, fast and slow, as pytest collects them.

    python scripts/test_inventory.py            # print the table
    python scripts/test_inventory.py --check    # exit 1 if docs/testing.md's table differs
    python scripts/test_inventory.py --write    # replace docs/testing.md's table with the collected one
"""

import argparse
import ast
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- test-inventory:begin -->", "<!-- test-inventory:end -->"


def _collect(marker: str) -> Counter:
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", marker, "-p", "no:cacheprovider"],
                         cwd=REPO, capture_output=True, text=True, check=False).stdout
    return Counter(line.split("::", 1)[0] for line in out.splitlines() if "::" in line)


def _about(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = " ".join(doc.split("\n\n")[0].split())
    sentence = re.split(r"(?<=[.;])\s", first, maxsplit=1)[0].rstrip(".;")
    return (sentence if len(sentence) <= 150 else sentence[:147].rstrip() + "...").replace("|", "\\|")


def table() -> str:
    fast, slow = _collect("not slow"), _collect("slow")
    rows = ["| test file | what it covers | tests | slow |", "| --- | --- | ---: | ---: |"]
    for name in sorted(set(fast) | set(slow)):
        rows.append(f"| `{name}` | {_about(REPO / name)} | {fast[name]} | {slow[name]} |")
    rows.append(f"| **all** | | **{sum(fast.values())}** | **{sum(slow.values())}** |")
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    text = table()
    if not (args.check or args.write):
        print(text)
        return 0
    readme = (REPO / "docs" / "testing.md").read_text()
    inside = readme.split(BEGIN, 1)[1].split(END, 1)[0].strip() if BEGIN in readme else ""
    if args.write:
        if BEGIN not in readme:
            print(f"docs/testing.md has no {BEGIN} marker")
            return 1
        head, rest = readme.split(BEGIN, 1)
        (REPO / "docs" / "testing.md").write_text(f"{head}{BEGIN}\n{text}\n{END}{rest.split(END, 1)[1]}")
        return 0
    if inside != text:
        print("docs/testing.md's test table is stale: run python scripts/test_inventory.py --write")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
