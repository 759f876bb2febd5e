"""experiments/commissioning.md (issue 24, part 6) is generated from the runs saved in
experiments/runs_commissioning by experiments/commissioning.py: regenerated here byte for byte (so
no number in it can be edited by hand), its pooled counts recomputed from the per-arm JSON files,
and a missing or malformed run file refused in one line naming it. No simulation: the saved files only."""

import importlib.util
import json
import math
import re
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "experiments" / "commissioning.py"
RUNS = REPO / "experiments" / "runs_commissioning"
REPORT = REPO / "experiments" / "commissioning.md"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("experiments_commissioning", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture()
def runs_copy(tmp_path):
    return Path(shutil.copytree(RUNS, tmp_path / "runs"))


def _table(text: str, heading: str) -> list[list[str]]:
    """The rows (cells) of the first table after ``heading``."""
    lines = text.split(heading, 1)[1].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    rows = []
    for ln in lines[start:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return [r for r in rows[2:]]  # below the header and its rule


def _summed_counts() -> dict:
    """{(noise, knowing, diagnoser): [healthy n, false alarms, 0.5 n, correct, 0.1 n, correct]} summed over
    the arms' JSON files, read here without the script."""
    out = {}
    for path in sorted(RUNS.glob("arm*/scores/n*/*/*.json")):
        if path.name == "residual.json":
            continue
        d = json.loads(path.read_text())
        key = (float(path.parts[-3][1:]), path.parts[-2], path.stem)
        assert (d["noise_mm"], d["knowing"], d["diagnoser"]) == key, path
        row = [d["healthy"]["n"], d["healthy"]["false_alarms"]]
        for size in ("0.5", "0.1"):
            row += [d["faults"][size]["n"], d["faults"][size]["correct"]]
        out[key] = [a + b for a, b in zip(out.get(key, [0] * 6), row)]
    return out


def test_the_report_is_regenerated_byte_for_byte(script):
    assert script.make_report(RUNS).encode("utf-8") == REPORT.read_bytes()


def test_the_pooled_counts_are_the_sums_of_the_arms_counts(script):
    text = REPORT.read_text()
    rows = _table(text, "## Counts behind the tables")
    got = {(float(r[0]), r[1], r[2]): [int(x) for x in r[3:]] for r in rows}
    assert got == _summed_counts()
    arms = json.loads((RUNS / "manifest.json").read_text())["arms"]
    assert len(list(RUNS.glob("arm*/arm.json"))) == arms >= 2
    # table (a): each pooled percentage is 100 x the summed count over the summed n
    summed = _summed_counts()
    labels = {"nominal": "nominal", "calibration": "calibration", "commissioned (60 s)": "commissioned_L60",
              "reference (exact nominal arm)": "reference"}
    table_a = _table(text, "## (a) False alarms")
    assert len(table_a) == 12
    for diag, knowing, *cells in table_a:
        c = summed[(0.05, labels[knowing], diag)]
        for cell, (n, hits) in zip(cells, ((c[0], c[1]), (c[2], c[3]), (c[4], c[5]))):
            assert cell.split(" ")[0] == f"{100 * hits / n:.2f}", (diag, knowing, cell)


def test_the_commissioning_files_say_what_the_tables_use():
    """Every saved commissioning.yaml loads with load_commissioning and gives the clock offset its
    commissioning.json holds; a refused run has its one line and no yaml. The folder holds JSON and
    YAML only, well under 2 MB."""
    from ur10fd.io.commissioning import load_commissioning

    facts = sorted(RUNS.glob("arm*/commissioning/*/commissioning.json"))
    assert facts
    for path in facts:
        c = json.loads(path.read_text())
        yaml_path = path.parent / "commissioning.yaml"
        if c["refused"] is not None:
            assert "\n" not in c["refused"] and "too short" in c["refused"] and not yaml_path.exists()
            continue
        cf = load_commissioning(yaml_path, robot="ur10")
        assert cf.time_offset_s == c["time_offset_s"]
        assert math.isclose(cf.data["residuals"]["after"]["held_out"]["position_mm"],
                            c["residuals"]["after"]["held_out"]["position_mm"])
    files = [p for p in RUNS.rglob("*") if p.is_file()]
    assert {p.suffix for p in files} <= {".json", ".yaml"}
    assert sum(p.stat().st_size for p in files) < 2_000_000


@pytest.mark.parametrize("what", ["missing", "not json", "bad count", "missing key"])
def test_a_missing_or_malformed_run_file_is_refused_in_one_line(script, runs_copy, what):
    target = runs_copy / "arm1" / "scores" / "n0.05" / "commissioned_L60" / "bayes.json"
    if what == "missing":
        target.unlink()
    elif what == "not json":
        target = runs_copy / "arm0" / "commissioning" / "L60_n0.05" / "commissioning.json"
        target.write_text('{"arm": 0, "residuals": ')
    elif what == "bad count":
        d = json.loads(target.read_text())
        d["healthy"]["false_alarms"] = "3"
        target.write_text(json.dumps(d))
    else:
        target = runs_copy / "arm0" / "arm.json"
        d = json.loads(target.read_text())
        del d["time_offset_s"]
        target.write_text(json.dumps(d))
    with pytest.raises(script.RunFileError) as e:
        script.make_report(runs_copy)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(target.resolve())), msg


def test_the_command_line_fails_in_one_line_and_writes_nothing(script, runs_copy, capsys):
    (runs_copy / "manifest.json").unlink()
    out = runs_copy / "report.md"
    assert script.main(["report", "--runs", str(runs_copy), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str((runs_copy / "manifest.json").resolve()) in err and "missing" in err
    assert not out.exists()


def test_the_report_names_every_goal_with_its_verdict():
    rows = _table(REPORT.read_text(), "## (d) The issue's goals")
    assert len(rows) >= 6
    assert all(r[2] in ("met", "**not met**") for r in rows)
    assert any(re.search(r"clock offset within", r[0]) for r in rows)
