"""``python -m ur10fd.report RUNS_DIR [--out experiments]``: the reproduction's tables and figures,
generated from saved run outputs (every ``metrics.json`` below RUNS_DIR), never typed.

- ``table_v.md``: test metrics per (protocol, fault size, sampling rate), mean and spread over
  seeds, beside the study's Table V;
- ``table_vi.md``: whole-data-set metrics of the models trained at 200 Hz / 0.5 deg without
  disturbance, per (A, f), beside the study's Table VI, with the study's exported network;
- ``tradeoff.md``: sampling rate, samples, measured training wall time, accuracy;
- ``variants.md``: seed-protocol variants (tags ``seed_*``) at every size, beside Table V;
- ``closeness.md``: every protocol's 0.1 deg accuracy beside the published row, ranked by gap;
- ``figures/``: the study's Fig. 4 (confusion matrix, ROC at 200 Hz / 0.5 deg) and Figs. 5-6
  (f = 3 Hz, A = 0.1 and 0.3), copied from the runs that made them.

Protocols are the runs' ``tag`` (``seed``, ``adam``, ``best`` ...); the exported network is
``exported``. Percentages everywhere but cross-entropy. The cross-entropy shown is
``cross_entropy_per_element`` (MATLAB's normalisation, comparable with the study's).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import statistics
import sys
from collections import defaultdict
from pathlib import Path
from typing import Iterable, Optional

from ur10fd.resources import paper_tables

DEFAULT_PAPER = paper_tables()
METRICS = ("accuracy", "cross_entropy_per_element", "precision", "recall", "auroc")
HEAD = {"accuracy": "accuracy", "cross_entropy_per_element": "cross-entropy", "precision": "precision",
        "recall": "recall", "auroc": "AUC"}
PROTOCOL_ORDER = ["seed", "adam", "best", "exported"]


# --------------------------------------------------------------------------------------------
def load_runs(root: Path) -> tuple[list[dict], list[dict]]:
    """(training runs, evaluation runs): every completed metrics.json below ``root``."""
    if not root.is_dir():
        raise ValueError(f"runs directory {str(root)!r} does not exist")
    train, evals = [], []
    for p in sorted(root.rglob("metrics.json")):
        try:
            m = json.loads(p.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{p}: not valid JSON ({exc})") from None
        if m.get("status") != "completed":
            continue
        m["_dir"] = p.parent
        if "test" in m:
            train.append(m)
        elif "metrics" in m:
            evals.append(m)
    return train, evals


def _f(v) -> float:
    return float("nan") if v is None else float(v)


def mean_sd(values: list[float]) -> tuple[float, float, int]:
    vals = [v for v in values if not math.isnan(v)]
    if not vals:
        return float("nan"), float("nan"), 0
    return statistics.fmean(vals), (statistics.stdev(vals) if len(vals) > 1 else 0.0), len(vals)


#: From this many seeds on, a cell shows the median and the 95 % interval of its runs instead of
#: mean ± sd: a chaotic protocol's runs are not normal (an early stop a few epochs apart moves a
#: 0.1 deg run by tens of points), and a paper's single run is judged against the runs' spread.
MEDIAN_FROM = 10


def quantile(values: list[float], q: float) -> float:
    """The q-quantile of ``values`` with linear interpolation between order statistics (numpy's
    default, type 7)."""
    v = sorted(values)
    if not v:
        return float("nan")
    h = (len(v) - 1) * q
    lo = math.floor(h)
    return v[lo] + (h - lo) * (v[min(lo + 1, len(v) - 1)] - v[lo])


def interval(values: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """(median, low, high): the median and the central ``level`` interval of the runs' values."""
    vals = [v for v in values if not math.isnan(v)]
    a = (1 - level) / 2
    return quantile(vals, 0.5), quantile(vals, a), quantile(vals, 1 - a)


def fmt(metric: str, values: list[float]) -> str:
    m, sd, n = mean_sd(values)
    if n == 0:
        return "–"
    scale, digits = (1.0, 4) if metric == "cross_entropy_per_element" else (100.0, 2)
    if n >= MEDIAN_FROM:
        med, lo, hi = (scale * x for x in interval(values))
        return f"{med:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"
    return f"{scale * m:.{digits}f}" + (f" ± {scale * sd:.{digits}f}" if n > 1 else "")


def fmt_paper(metric: str, v: Optional[float]) -> str:
    if v is None:
        return "–"
    return f"{v:.4f}" if metric == "cross_entropy_per_element" else f"{v:.2f}"


def _protocols(tags: Iterable[str]) -> list[str]:
    tags = set(tags)
    return [t for t in PROTOCOL_ORDER if t in tags] + sorted(tags - set(PROTOCOL_ORDER))


def _close(a: float, b: float) -> bool:
    return abs(float(a) - float(b)) < 1e-9


def _paper_rows(paper: dict, table: str) -> list[dict]:
    t = paper[table]
    return [dict(zip(t["columns"], row)) for row in t["rows"]]


def _paper_metric(row: Optional[dict], metric: str) -> Optional[float]:
    if row is None:
        return None
    return row[{"cross_entropy_per_element": "cross_entropy", "auroc": "auc"}.get(metric, metric)]


# --------------------------------------------------------------------------------------------
def metric_sections(heads: tuple[str, str], cells: list[tuple], tags: list[str], groups: dict, label, paper_for,
                    scores_key: str) -> list[str]:
    """One Markdown table per metric: a row per cell (two key columns), the paper's value, then
    mean ± sd (n) per protocol. ``groups[(tag, *cell)]`` holds the runs; their scores are under
    ``scores_key`` (``test`` for training runs, ``metrics`` for evaluations)."""
    out = []
    for metric in METRICS:
        out.append(f"\n## {HEAD[metric]}\n")
        out.append(f"| {heads[0]} | {heads[1]} | paper | " + " | ".join(f"{t} (n)" for t in tags) + " |")
        out.append("| --- | --- | --- | " + " | ".join("---" for _ in tags) + " |")
        for cell in cells:
            vals = []
            for t in tags:
                g = groups.get((t, *cell), [])
                vals.append(f"{fmt(metric, [_f(r[scores_key].get(metric)) for r in g])} ({len(g)})" if g else "–")
            k0, k1 = label(cell)
            out.append(f"| {k0} | {k1} | {fmt_paper(metric, _paper_metric(paper_for(cell), metric))} | "
                       + " | ".join(vals) + " |")
    return out


def table_v(train: list[dict], paper: dict, tags: Optional[list[str]] = None, title: str = "Table V") -> str:
    rows = [r for r in train if _f(r["config"]["disturbance"]["amplitude_deg"]) == 0.0]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        c = r["config"]
        groups[(c.get("tag") or "untagged", float(c["fault_deg"]), float(c["freq"]))].append(r)
    tags = tags or _protocols(t for t, _, _ in groups)
    paper_rows = _paper_rows(paper, "table_v_static_offset") if paper else []
    cells = sorted({(fd, fr) for t, fd, fr in groups if t in tags}, key=lambda k: (-k[0], k[1]))
    out = [f"# {title}: static offsets, test split\n",
           f"Mean ± standard deviation over seeds (n = seeds per cell); from {MEDIAN_FROM} seeds on, the median "
           "[2.5 %, 97.5 %] of the runs (their central 95 % interval). Percentages except cross-entropy. "
           "`paper` is the study's published value.\n"]
    def paper_for(cell):
        return next((p for p in paper_rows if _close(p["fault_deg"], cell[0]) and _close(p["freq_hz"], cell[1])), None)

    out += metric_sections(("fault (deg)", "rate (Hz)"), cells, tags, groups, lambda c: (f"{c[0]:g}", f"{c[1]:g}"),
                           paper_for, "test")
    return "\n".join(out) + "\n"


def table_vi(evals: list[dict], paper: dict, train_freq: float = 200.0, train_fault: float = 0.5) -> str:
    def trained_here(e: dict) -> bool:
        t = e.get("trained_on")
        if t is None:  # the exported network: trained at 200 Hz / 0.5 deg
            return True
        return (_close(t["freq"], train_freq) and _close(t["fault_deg"], train_fault)
                and _f((t.get("disturbance") or {}).get("amplitude_deg", 0.0)) == 0.0)

    rows = [e for e in evals if e.get("split") == "all" and trained_here(e)
            and _close(e["scenario"]["freq"], train_freq) and _close(e["scenario"]["fault_deg"], train_fault)]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for e in rows:
        s = e["scenario"]
        tag = "exported" if e["checkpoint_kind"] == "exported" else ((e.get("trained_on") or {}).get("tag") or "untagged")
        A = float(s["amplitude_deg"])
        f = None if A == 0.0 else float(s["disturbance_hz"])
        key = (tag, A, f)
        # a baseline (A = 0) evaluated at several f is one scenario: count each checkpoint once
        if A == 0.0 and any(x["checkpoint"] == e["checkpoint"] for x in groups[key]):
            continue
        groups[key].append(e)
    tags = _protocols(t for t, _, _ in groups)
    paper_rows = _paper_rows(paper, "table_vi_dynamic_disturbance") if paper else []
    cells = sorted({(A, f) for _, A, f in groups}, key=lambda k: (k[1] or 0, k[0]))
    out = [f"# Table VI: disturbance A sin(2 pi f t) on the faulty joint, models trained at {train_freq:g} Hz / "
           f"{train_fault:g} deg without disturbance, evaluated on the whole data set\n",
           "Mean ± standard deviation over seeds (n); percentages except cross-entropy. `exported` is the "
           "study's own network.\n"]
    def paper_for(cell):
        A, f = cell
        return next((p for p in paper_rows if _close(p["amplitude_deg"], A)
                     and (p["disturbance_freq_hz"] is None if f is None else p["disturbance_freq_hz"] is not None
                          and _close(p["disturbance_freq_hz"], f))), None)

    out += metric_sections(("f (Hz)", "A (deg)"), [(f, A) for A, f in cells], tags,
                           {(t, f, A): g for (t, A, f), g in groups.items()},
                           lambda c: ("–" if c[0] is None else f"{c[0]:g}", f"{c[1]:g}"),
                           lambda c: paper_for((c[1], c[0])), "metrics")
    return "\n".join(out) + "\n"


def tradeoff(train: list[dict], tags: Optional[list[str]] = None) -> str:
    rows = [r for r in train if _f(r["config"]["disturbance"]["amplitude_deg"]) == 0.0]
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["config"].get("tag") or "untagged", float(r["config"]["freq"]), float(r["config"]["fault_deg"]))].append(r)
    tags = tags or _protocols(t for t, _, _ in groups)
    out = ["# Trade-off: sampling rate, data-set size, training time, accuracy\n",
           "Training wall time as measured per job (mean over seeds, seconds, whole job: data, training, "
           "evaluation, outputs); test accuracy in %.\n",
           "| protocol | rate (Hz) | samples (7N) | fault (deg) | wall time (s) | accuracy | epochs |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in tags:
        for (tag, fr, fd) in sorted(k for k in groups if k[0] == t):
            g = groups[(tag, fr, fd)]
            n = g[0]["n_train"] + g[0]["n_val"] + g[0]["n_test"]
            wall, _, _ = mean_sd([r["wall_time_s"] for r in g])
            ep, _, _ = mean_sd([float(r["epochs_run"]) for r in g])
            out.append(f"| {t} | {fr:g} | {n} | {fd:g} | {wall:.1f} | {fmt('accuracy', [r['test']['accuracy'] for r in g])} | {ep:.0f} |")
    return "\n".join(out) + "\n"


def closeness(train: list[dict], paper: dict, fault_deg: float = 0.1) -> str:
    """Which protocol reproduces the published row at ``fault_deg``: per tag and rate, the median
    and central 95 % interval of its runs' test accuracy beside the paper's value; protocols ranked
    by how many of the paper's rates fall inside their interval, then by the mean absolute gap of
    their medians."""
    rows = [r for r in train if _close(r["config"]["fault_deg"], fault_deg)
            and _f(r["config"]["disturbance"]["amplitude_deg"]) == 0.0]
    paper_rows = {float(p["freq_hz"]): p["accuracy"] for p in _paper_rows(paper, "table_v_static_offset")
                  if _close(p["fault_deg"], fault_deg)} if paper else {}
    rates = sorted({float(r["config"]["freq"]) for r in rows})
    by_tag: dict[str, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        by_tag[r["config"].get("tag") or "untagged"][float(r["config"]["freq"])].append(100 * r["test"]["accuracy"])
    out = [f"# Which protocol reproduces the published {fault_deg:g} deg row\n",
           "Test accuracy (%) over seeds: the median and, in brackets, the central 95 % interval of the runs "
           "(2.5 % and 97.5 % quantiles, linear interpolation). A protocol whose early stop turns a few ulps into "
           "another stopping epoch spreads widely, so the published value (one run) is judged by whether it falls "
           "inside the interval. Ranked by the rates where it does (`inside`), then by the mean absolute gap "
           "between the medians and the paper (points).\n",
           "| protocol | " + " | ".join(f"{fr:g} Hz" for fr in rates) + " | inside | median gap (points) | seeds |",
           "| --- | " + " | ".join("---" for _ in rates) + " | --- | --- | --- |",
           "| paper | " + " | ".join(f"{paper_rows.get(fr, float('nan')):.2f}" for fr in rates) + " | | 0 | |"]
    scored = []
    for tag, per_rate in by_tag.items():
        stats = {fr: interval(v) for fr, v in per_rate.items()}
        inside = sum(1 for fr, (_, lo, hi) in stats.items() if fr in paper_rows and lo <= paper_rows[fr] <= hi)
        gaps = [abs(stats[fr][0] - paper_rows[fr]) for fr in stats if fr in paper_rows]
        scored.append((-inside, statistics.fmean(gaps) if gaps else float("inf"), tag, stats, inside,
                       sum(1 for fr in stats if fr in paper_rows), min(len(v) for v in per_rate.values())))
    for _, gap, tag, stats, inside, n_rates, n in sorted(scored):
        cells = " | ".join(f"{stats[fr][0]:.2f} [{stats[fr][1]:.2f}, {stats[fr][2]:.2f}]" if fr in stats else "–"
                           for fr in rates)
        out.append(f"| {tag} | {cells} | {inside} of {n_rates} | {gap:.2f} | {n} |")
    out += ["", gap_by_fault(train, paper)]
    return "\n".join(out) + "\n"


def gap_by_fault(train: list[dict], paper: dict) -> str:
    """Per protocol and fault size, the mean absolute gap (points) of its mean test accuracy to the
    study's Table V over the rates it ran; and over all its cells."""
    paper_acc = {(float(p["fault_deg"]), float(p["freq_hz"])): p["accuracy"]
                 for p in _paper_rows(paper, "table_v_static_offset")}
    acc: dict[str, dict[tuple, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in train:
        c = r["config"]
        if _f(c["disturbance"]["amplitude_deg"]) == 0.0:
            acc[c.get("tag") or "untagged"][(float(c["fault_deg"]), float(c["freq"]))].append(100 * r["test"]["accuracy"])
    faults = sorted({fd for fd, _ in paper_acc}, reverse=True)
    out = ["## Gap to the paper at every fault size\n",
           "Mean absolute gap (points) between a protocol's mean test accuracy and the study's, over the rates "
           "it ran at that size (– where it did not run); the last column over all its cells.\n",
           "| protocol | " + " | ".join(f"{fd:g} deg" for fd in faults) + " | all cells | cells |",
           "| --- | " + " | ".join("---" for _ in faults) + " | --- | --- |"]
    rows = []
    for tag, cells in acc.items():
        gaps = {k: abs(statistics.fmean(v) - paper_acc[k]) for k, v in cells.items() if k in paper_acc}
        per_fault = [[g for (fd, _), g in gaps.items() if _close(fd, f)] for f in faults]
        rows.append((statistics.fmean(gaps.values()) if gaps else float("inf"), tag, per_fault, len(gaps)))
    for allgap, tag, per_fault, n in sorted(rows):
        cols = " | ".join(f"{statistics.fmean(g):.2f}" if g else "–" for g in per_fault)
        out.append(f"| {tag} | {cols} | {allgap:.2f} | {n} |")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------
def copy_figures(train: list[dict], evals: list[dict], out: Path, protocol: str = "seed") -> list[str]:
    """Fig. 4 from the first-seed ``protocol`` run at 200 Hz / 0.5 deg; Figs. 5-6 from its
    evaluations at f = 3 Hz, A = 0.1 / 0.3."""
    written = []
    fig_dir = out / "figures"

    def grab(src_dir: Path, prefix: str):
        for name in ("confusion_matrix", "roc"):
            src = src_dir / "figures" / f"{name}.png"
            if src.is_file():
                fig_dir.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, fig_dir / f"{prefix}_{name}.png")
                written.append(f"{prefix}_{name}.png")

    cands = sorted((r for r in train if (r["config"].get("tag") or "") == protocol and _close(r["config"]["freq"], 200)
                    and _close(r["config"]["fault_deg"], 0.5) and _f(r["config"]["disturbance"]["amplitude_deg"]) == 0),
                   key=lambda r: r["config"]["seed"])
    if cands:
        grab(Path(cands[0]["_dir"]), "fig4_200hz_0p5deg")
        run = Path(cands[0]["_dir"]).parts[-2:]  # (sweep, job): the checkpoint path may be relative to anywhere
        for A, name in ((0.1, "fig5_f3hz_a0p1"), (0.3, "fig6_f3hz_a0p3")):
            e = [e for e in evals if Path(e["checkpoint"]).parts[-4:-2] == run
                 and _close(e["scenario"]["amplitude_deg"], A) and _close(e["scenario"]["disturbance_hz"], 3)]
            if e:
                grab(Path(e[0]["_dir"]), name)
    return written


#: What ``--only`` may name: the study's reproduction tables, the any-motion study, the sequence
#: model's study (temporal.md) or the several-faults study (multifault.md).
REPORTS = ("study", "workspace", "temporal", "multifault")


def write_report(runs: Path, out: Path, paper_path: Optional[Path] = DEFAULT_PAPER,
                 only: Optional[str] = None) -> list[Path]:
    """Every table the runs below ``runs`` make (``only``: just ``study``'s or ``workspace``'s)."""
    from ur10fd.jobs.workspace_report import workspace_md

    if only is not None and only not in REPORTS:
        raise ValueError(f"--only {only!r} is not allowed: must be one of {', '.join(REPORTS)}")
    train, evals = load_runs(runs)
    if not train and not evals:
        raise ValueError(f"no completed metrics.json below {str(runs)!r}")
    if only in ("temporal", "multifault"):
        from ur10fd.jobs.temporal_report import multifault_md, temporal_md

        named = [e for e in evals if e.get("test_set")]
        if not named:
            raise ValueError(f"no evaluation over a test_set below {str(runs)!r}: nothing for {only}.md")
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{only}.md").write_text((temporal_md if only == "temporal" else multifault_md)(named, train))
        return [out / f"{only}.md"]
    # the any-motion study: evaluations over a named test set, and the workspace training runs
    ws_evals = [e for e in evals if e.get("test_set")]
    ws_train = [r for r in train if (r["config"].get("tag") or "") == "workspace"]
    evals = [e for e in evals if not e.get("test_set")]
    train = [r for r in train if (r["config"].get("tag") or "") != "workspace"]
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if ws_evals and only != "study":
        (out / "workspace.md").write_text(workspace_md(ws_evals, ws_train))
        written.append(out / "workspace.md")
    if only == "workspace":
        if not written:
            raise ValueError(f"no evaluation over a test_set below {str(runs)!r}: nothing for workspace.md")
        return written
    paper = json.loads(Path(paper_path).read_text()) if paper_path and Path(paper_path).is_file() else {}
    main_tags = [t for t in _protocols(r["config"].get("tag") or "untagged" for r in train) if not t.startswith("seed_")]
    variant_tags = [t for t in _protocols(r["config"].get("tag") or "" for r in train) if t.startswith("seed_")]
    if train:
        (out / "table_v.md").write_text(table_v(train, paper, main_tags))
        (out / "tradeoff.md").write_text(tradeoff(train, main_tags))
        written += [out / "table_v.md", out / "tradeoff.md"]
    if variant_tags:
        (out / "variants.md").write_text(table_v(train, paper, variant_tags, "Seed-protocol variants"))
        written.append(out / "variants.md")
    if train and paper:
        (out / "closeness.md").write_text(closeness(train, paper))
        written.append(out / "closeness.md")
    if evals:
        (out / "table_vi.md").write_text(table_vi(evals, paper))
        written.append(out / "table_vi.md")
    written += [out / "figures" / f for f in copy_figures(train, evals, out)]
    return written


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ur10fd.report", description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, help="folder holding the sweeps (every metrics.json below it is read)")
    ap.add_argument("--out", type=Path, default=Path("experiments"), help="where the tables go (default: experiments)")
    ap.add_argument("--paper", type=Path, default=DEFAULT_PAPER, help="the study's tables (paper_tables.json)")
    ap.add_argument("--only", choices=REPORTS, default=None,
                    help="only the study's tables (Tables V, VI ...), or only workspace.md, temporal.md or multifault.md")
    args = ap.parse_args(argv)
    try:
        written = write_report(args.runs, args.out, args.paper, args.only)
    except ValueError as exc:
        from ur10fd.jobs.entry import LINE_MAX, cut_line

        print(f"ur10fd.report: error: {cut_line(exc, LINE_MAX, None)}", file=sys.stderr)  # issue 23 D9: bounded
        return 2
    for p in written:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
