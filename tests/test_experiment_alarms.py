"""experiments/alarms.md (issue 22 item 3: the CUSUM alarm's operating characteristic) is generated
from the runs saved in experiments/runs_alarms by experiments/alarms.py: regenerated here byte for
byte (so no number in it can be edited by hand), its pooled delays and measured false-alarm rates
recomputed from the per-(model, noise) JSON files without the script, and a missing or malformed
run file refused in one line naming it. No simulation: the saved files only."""

import importlib.util
import json
import math
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "experiments" / "alarms.py"
RUNS = REPO / "experiments" / "runs_alarms"
REPORT = REPO / "experiments" / "alarms.md"
FIGURE = REPO / "experiments" / "figures" / "alarms_oc.png"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("experiments_alarms", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture()
def runs_copy(tmp_path):
    return Path(shutil.copytree(RUNS, tmp_path / "runs"))


def _table(text: str, heading: str) -> list[list[str]]:
    """The rows (cells) of the first table after ``heading``, below its header and rule."""
    lines = text.split(heading, 1)[1].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("| "))
    rows = []
    for ln in lines[start:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return rows[2:]


def _unit(model: str, noise: str) -> dict:
    return json.loads((RUNS / model / f"n{noise}.json").read_text())


def _quantile(delays, q):
    """Independently: misses as +inf, the ceil(q n)-th smallest."""
    xs = sorted(math.inf if d is None else d for d in delays)
    k = max(1, math.ceil(q * len(xs) - 1e-9))
    return xs[k - 1]


def _ms(x, run_ms):
    return f"> {run_ms:.0f}" if math.isinf(x) else f"{x:.1f}"


def _rate(x):
    return "0" if x == 0 else f"{x:.3g}"


def test_the_report_is_regenerated_byte_for_byte(script):
    assert script.make_report(RUNS).encode("utf-8") == REPORT.read_bytes()


def test_the_pooled_delays_are_those_of_the_runs(script):
    """Table (b): every median / p95 and every missed, FA, wrong count, recomputed from the JSON."""
    man = json.loads((RUNS / "manifest.json").read_text())
    run_ms = man["run_s"] * 1000.0
    rows = _table(REPORT.read_text(), "## (b) Detection delay")
    assert len(rows) >= len(man["models"]) * len(man["noises"])  # at least the 0+ row of every unit
    methods = {"fit": "fit", "bound": "bound"}
    for model, noise_cell, label, *cells in rows:
        noise = noise_cell.split(" / ")[0]
        u = _unit(model, noise)
        method, key = ("zero", "0+") if label == "0+" else (methods[label.split(" ")[0]], label.split(" ")[1])
        assert len(cells) == 2 * len(man["sizes_deg"])
        for i, size in enumerate(man["sizes_deg"]):
            cell = u["delays"]["sizes"][f"{size:g}"]
            d = cell["thresholds"][method][key]
            ms = d["delay_ms"]
            assert len(ms) == 6 * man["runs_per_cell"]
            want = f"{_ms(_quantile(ms, 0.5), run_ms)} / {_ms(_quantile(ms, 0.95), run_ms)}"
            assert cells[2 * i] == want, (model, noise, label, size)
            missed = sum(v is None for v in ms)
            fa = sum(1 for x in d["pre_onset_alarms"] if x > 0)
            wrong = sum(1 for r, j, v in zip(cell["runs"], d["joint"], ms) if v is not None and j != r["joint"])
            assert cells[2 * i + 1] == f"{missed}, {fa}, {wrong}", (model, noise, label, size)
    # every unit's h -> 0+ row is there, and every fitted rate's
    labels = {(r[0], r[1].split(" / ")[0], r[2]) for r in rows}
    for model in man["models"]:
        for noise, _ in man["noises"]:
            u = _unit(model, f"{noise:g}")
            assert (model, f"{noise:g}", "0+") in labels
            for key in u["test"]["thresholds"]["fit"]:
                assert (model, f"{noise:g}", f"fit {key}") in labels


def test_the_measured_false_alarm_rates_are_the_counts_over_the_hours():
    """Table (a): alarms / hours, the rate, its exact Poisson interval and the ratio to the chosen rate."""
    from scipy.stats import chi2

    man = json.loads((RUNS / "manifest.json").read_text())
    chosen = {"1 per hour": "1/h", "1 per 8 h": "1/8h", "1 per week": "1/week"}
    rows = _table(REPORT.read_text(), "## (a) Thresholds and false alarms")
    seen = 0
    for model, noise_cell, rate_cell, h_cell, how, count_cell, fa_cell, ratio in rows:
        u = _unit(model, noise_cell.split(" / ")[0])
        if rate_cell == "any":
            method, key = "zero", "0+"
        elif how.startswith("not fitted"):
            continue
        else:
            method, key = ("bound" if how == "Wald-Lorden bound" else "fit"), chosen[rate_cell]
        at = u["test"]["thresholds"][method][key]
        if method != "zero":
            assert h_cell == (f"{at['h']:.3f}" if at["h"] >= 0.001 else f"{at['h']:.2g}")
        if method == "fit":
            assert math.isclose(u["fit"]["fits"][key]["h"], at["h"])
        k, hours = at["alarms"], u["test"]["hours"]
        assert count_cell == f"{k} / {hours:.2f}"
        lo = 0.0 if k == 0 else chi2.ppf(0.025, 2 * k) / 2
        hi = chi2.ppf(0.975, 2 * k + 2) / 2
        assert fa_cell == f"{_rate(k / hours)} [{_rate(lo / hours)}, {_rate(hi / hours)}]", (model, noise_cell, key)
        if method != "zero":
            assert ratio == f"{k / hours / man['rates'][key]:.2f}"
        seen += 1
    assert seen >= len(man["models"]) * len(man["noises"])
    # the issue's >= 10 h of TEST per row, except where the manifest says workspace_seq had fewer
    for model in man["models"]:
        for noise, _ in man["noises"]:
            hours = _unit(model, f"{noise:g}")["test"]["hours"]
            assert hours >= (man["seq_test_hours"] if model == "workspace_seq" else man["test_hours"])
    assert man["test_hours"] >= 10


def test_the_goals_have_their_verdicts():
    rows = _table(REPORT.read_text(), "## (c) The issue's goals")
    assert len(rows) == 4
    assert all(r[2] in ("met", "**not met**") for r in rows)
    assert sum("false alarms per hour" in r[0] for r in rows) == 2
    assert sum("median delay" in r[0] for r in rows) == 2


def test_the_saved_runs_are_small_json_and_one_figure():
    files = [p for p in RUNS.rglob("*") if p.is_file()]
    assert files and {p.suffix for p in files} == {".json"}
    assert sum(p.stat().st_size for p in files) < 2_000_000
    assert FIGURE.is_file() and FIGURE.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("what", ["missing", "not json", "bad delay", "missing key", "bad fit"])
def test_a_missing_or_malformed_run_file_is_refused_in_one_line(script, runs_copy, what):
    target = runs_copy / "workspace" / "n0.1.json"
    if what == "missing":
        target.unlink()
    elif what == "not json":
        target = runs_copy / "bayes" / "n0.5.json"
        target.write_text('{"model": "bayes", "fit": ')
    else:
        d = json.loads(target.read_text())
        if what == "bad delay":
            d["delays"]["sizes"]["0.2"]["thresholds"]["zero"]["0+"]["delay_ms"][3] = "fast"
        elif what == "missing key":
            del d["test"]["hours"]
        else:
            key = next(k for k, f in d["fit"]["fits"].items() if "refused" not in f)
            d["fit"]["fits"][key]["h"] = -1.0
        target.write_text(json.dumps(d))
    with pytest.raises(script.RunFileError) as e:
        script.make_report(runs_copy)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(target.resolve())), msg


def test_the_command_line_fails_in_one_line_and_writes_nothing(script, runs_copy, capsys):
    (runs_copy / "ls" / "n0.05.json").unlink()
    out, fig = runs_copy / "report.md", runs_copy / "fig.png"
    assert script.main(["report", "--runs", str(runs_copy), "--out", str(out), "--figure", str(fig)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str((runs_copy / "ls" / "n0.05.json").resolve()) in err and "missing" in err
    assert not out.exists() and not fig.exists()
