"""The README quotes generated files; keep the quotes true."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_readme_quotes_bench_md():
    bench_md = (REPO / "bench.md").read_text().splitlines()
    readme = (REPO / "README.md").read_text()
    rows = [line for line in bench_md if line.startswith("| ")]
    assert len(rows) >= 10
    for line in rows:
        assert line in readme, f"README.md does not quote bench.md's line: {line}"


def test_readme_names_every_entry_point():
    readme = (REPO / "README.md").read_text()
    for cmd in ("python -m ur10fd.train", "python -m ur10fd.evaluate", "python -m ur10fd.monitor",
                "python -m ur10fd.export", "python -m ur10fd.report", "python -m ur10fd.bench", "make reproduce",
                "make test", "make train"):
        assert cmd in readme, cmd


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_readme_test_table_is_what_pytest_collects():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(REPO / "scripts" / "test_inventory.py"), "--check"], capture_output=True,
                       text=True, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr
