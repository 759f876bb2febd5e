"""The wheel ships every folder of the source tree (issue 21: ``ur10fd.bench`` was missing, and
setuptools printed ~600 warning lines for data folders absent from ``packages``)."""
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _folders(root: Path, prefix: str) -> set[str]:
    out = {prefix}
    for d in root.rglob("*"):
        if d.is_dir() and "__pycache__" not in d.parts and any(f.is_file() for f in d.iterdir()):
            out.add(".".join([prefix, *d.relative_to(root).parts]))
    return out


def expected_packages() -> set[str]:
    want = _folders(REPO / "ur10fd", "ur10fd") | _folders(REPO / "conf", "ur10fd.conf")
    want |= _folders(REPO / "urdf", "ur10fd.urdf")
    want |= {f"hydra_plugins.{d.name}" for d in (REPO / "hydra_plugins").iterdir()
             if d.is_dir() and d.name != "__pycache__"}
    return want


def test_every_source_folder_is_a_listed_package():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    want = expected_packages()
    assert want - listed == set(), "folders missing from pyproject's packages"
    assert listed - want == set(), "packages in pyproject without a folder"


@pytest.mark.slow
def test_the_wheel_builds_without_warnings_and_holds_every_module(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(REPO)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    log = r.stdout + r.stderr
    assert "would be ignored" not in log and "is absent from" not in log, log[-2000:]
    (wheel,) = tmp_path.glob("ur10fd-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    source = {str(p.relative_to(REPO)) for p in (REPO / "ur10fd").rglob("*.py") if "__pycache__" not in p.parts}
    assert source - names == set()
    confs = {"ur10fd/" + str(p.relative_to(REPO)) for p in (REPO / "conf").rglob("*.yaml")}
    assert confs - names == set()


def test_entry_points_start_without_the_heavy_optional_imports():
    """A refused command or a monitor never pays for torchmetrics (which pulls scipy.signal) or
    pyplot: together 45 % of a job's start-up (issue 20); they load when first used."""
    code = ("import sys, ur10fd.train, ur10fd.evaluate, ur10fd.monitor, ur10fd.export; "
            "print(sorted(m for m in ('torchmetrics', 'matplotlib.pyplot', 'scipy.signal') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=REPO, env={**__import__("os").environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "[]"
