"""tests/weights.json from a pytest ``--durations=0`` report: each test file's total seconds
(setup + call + teardown), the order ``make test`` hands files to its workers (heaviest first,
so that the two workers end together). A scheduling hint only: a stale or missing file changes
the order, never a result.

    .venv/bin/python -m pytest -q -n 2 --dist loadfile --durations=0 > /tmp/durations.log
    .venv/bin/python scripts/test_weights.py /tmp/durations.log
"""

import collections
import json
import re
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "tests" / "weights.json"
LINE = re.compile(r"\s*([\d.]+)s (?:call|setup|teardown)\s+(tests/[^:]+)::")


def main(argv: list) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_file():
        print("usage: python scripts/test_weights.py PYTEST_DURATIONS_LOG (pytest --durations=0 output)", file=sys.stderr)
        return 2
    total: collections.Counter = collections.Counter()
    for line in Path(argv[0]).read_text().splitlines():
        m = LINE.match(line)
        if m:
            total[m.group(2)] += float(m.group(1))
    if not total:
        print(f"{argv[0]}: no durations found (run pytest with --durations=0)", file=sys.stderr)
        return 2
    OUT.write_text(json.dumps({k: round(v, 2) for k, v in sorted(total.items())}, indent=1) + "\n")
    print(f"wrote {OUT}: {len(total)} files, {sum(total.values()):.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
