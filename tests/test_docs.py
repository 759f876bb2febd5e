"""The README and docs/ quote generated files and link each other; keep the quotes and links true."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_the_performance_page_quotes_bench_md():
    bench_md = (REPO / "bench.md").read_text().splitlines()
    page = (REPO / "docs" / "performance.md").read_text()
    rows = [line for line in bench_md if line.startswith("| ")]
    assert len(rows) >= 10
    for line in rows:
        assert line in page, f"docs/performance.md does not quote bench.md's line: {line}"


def test_readme_links_resolve():
    """Every relative link of the README and docs/ names a file that exists."""
    import re

    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" not in target:
                assert (page.parent / target).exists(), f"{page.relative_to(REPO)} links to missing {target}"


def test_readme_names_every_entry_point():
    readme = (REPO / "README.md").read_text()
    for cmd in ("python -m ur10fd.train", "python -m ur10fd.evaluate", "python -m ur10fd.monitor",
                "python -m ur10fd.export", "python -m ur10fd.commission", "python -m ur10fd.report", "python -m ur10fd.bench", "make reproduce",
                "make test", "make train"):
        assert cmd in readme, cmd


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_readme_test_table_is_what_pytest_collects():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(REPO / "scripts" / "test_inventory.py"), "--check"], capture_output=True,
                       text=True, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr
