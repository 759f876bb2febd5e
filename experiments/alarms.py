#!/usr/bin/env python
"""Issue 22, item 3: the CUSUM alarm's operating characteristic (``experiments/alarms.md`` and
``experiments/figures/alarms_oc.png``, generated from the runs saved in ``experiments/runs_alarms``).

    PY=.venv/bin/python
    $PY experiments/alarms.py run [--workers 2] [--out experiments/runs_alarms]
    $PY experiments/alarms.py report [--runs experiments/runs_alarms] [--out experiments/alarms.md]
    $PY experiments/alarms.py all                      # run, then report

``run``: per model (``workspace``, ``workspace_seq``, ``ls``, ``bayes``) and pose noise (0.05 / 0.1 /
0.5 mm with 0.01 / 0.01 / 0.05 deg), offline and batched, the per-sample evidence the monitor's
``decision=cusum`` sums (``posterior_llr(posteriors, log_prior)``) on

- FIT: ``--fit-hours`` of healthy random motions (seeds from :data:`FIT_SEED`), one stream of motions
  back to back as ``ur10fd.jobs.alarms.healthy_evidence`` makes it; ``threshold_for_rate`` fits h
  for 1 per hour, 1 per 8 hours and 1 per week (extrapolated where the data are too short: recorded);
- TEST: ``--test-hours`` of other healthy motions (seeds from :data:`TEST_SEED`): the false alarms
  with renewal at each fitted h (``renewal_alarm_counts``) and the measured curve threshold -> rate;
- DELAY runs: per joint x onset size (0.1, 0.2, 0.5 deg) ``--runs-per-cell`` runs of 12 s (fresh
  motions from :data:`DELAY_SEED`, back to back if one is short), a healthy prefix of 2 to 5 s then a
  constant offset on the joint; the CUSUM from the start of the run at each threshold: the first alarm
  at or after the onset (renewal after an alarm before it, which is counted as a false alarm).

Besides the fitted thresholds, every model's limit h -> 0+ (a sample alarms when some joint's LLR is
positive: what a model whose healthy evidence is never positive offers) and, for ``bayes``, the
Wald-Lorden bound h = ln(6 x 125 x 3600 / rate) (exact likelihood ratios: a guaranteed rate).
A model whose healthy statistic stays above 0 for more than :data:`MAX_EXCURSION_S` at a stretch
(drifting evidence) is not fitted: ``threshold_for_rate``'s exact count would step through that
excursion sample by sample.

One JSON per (model, noise) (``<model>/n<noise>.json``) and ``manifest.json``. The seeds are disjoint
from the monitor's threshold fitting (``ur10fd.jobs.alarms.HEALTHY_SEED`` = 2^20 on), from
``heldout_random``'s (3e9 on) and from training's (2^32 on). The units run in ``--workers``
processes of one torch thread each (each unit is deterministic, whatever the split).

``report``: reads only the saved files and writes the markdown and the figure; a missing or malformed
file is one line naming it (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
DEFAULT_RUNS = HERE / "runs_alarms"
DEFAULT_REPORT = HERE / "alarms.md"
DEFAULT_FIGURE = HERE / "figures" / "alarms_oc.png"
MADE_BY = "experiments/alarms.py"

MODELS = ("workspace", "workspace_seq", "ls", "bayes")
SHIPPED = ("workspace", "workspace_seq")
BASELINES = ("ls", "bayes")
#: (position mm, orientation deg) of the pose noise
NOISES = ((0.05, 0.01), (0.1, 0.01), (0.5, 0.05))
#: the operator's chosen rates: (key, false alarms per hour)
RATES = (("1/h", 1.0), ("1/8h", 0.125), ("1/week", 1.0 / 168.0))
SIZES_DEG = (0.1, 0.2, 0.5)
FIT_BASELINE_DEG = 0.1  # ls and bayes are told this fault size on the healthy (FIT, TEST) motions
HZ = 125.0
DOF = 6
FIT_SEED, TEST_SEED, DELAY_SEED = 10_000_000, 20_000_000, 30_000_000
FIT_HOURS, TEST_HOURS = 20.0, 10.0
SEQ_FIT_HOURS, SEQ_TEST_HOURS = 20.0, 10.0  # workspace_seq's (lower them to fit a budget: the report says so)
RUNS_PER_CELL = 20
PREFIX_S = (2.0, 5.0)  # the onset: uniform in this range, s from the start of the run
RUN_S = 12.0  # every delay run's length (its motions back to back, cut here)
MAX_EXCURSION_S = 600.0  # a healthy statistic above 0 for longer at a stretch: drifting evidence, not fitted
CURVE_TOP_RATE = 100.0  # the figure's curves start at this many false alarms per hour
CHUNK_MOTIONS = 48  # healthy motions per diagnosis call of a per-sample model
HEADLINE_NOISE_MM, HEADLINE_SIZE_DEG = 0.1, 0.1  # the figure's and the goals' cell
CURVE_POINTS = 40  # thresholds of the measured TEST curve
DELAY_CURVE_POINTS = 16  # thresholds of the figure's delay curve
#: goals of issue 22 item 3
GOAL_FACTOR, GOAL_DELAY_RATIO = 2.0, 1.5
GOAL_RATE, GOAL_DELAY_RATE = "1/h", "1/8h"
FLOOR_NATS = -math.log(1e-300)  # |llr| of a posterior at ur10fd.online.decision.POSTERIOR_FLOOR


class RunFileError(ValueError):
    """A run file the report cannot use: ``str()`` is one line naming it."""

    def __init__(self, path, reason: str):
        super().__init__(f"{_rel(path)}: {' '.join(str(reason).split())}")


def _rel(path) -> str:
    p = Path(path).resolve()
    try:
        return p.relative_to(REPO).as_posix()
    except ValueError:
        return str(p)


def noise_key(noise_mm: float) -> str:
    return f"n{noise_mm:g}"


def unit_path(runs: Path, model: str, noise_mm: float) -> Path:
    return Path(runs) / model / f"{noise_key(noise_mm)}.json"


def _write_json(path: Path, data) -> None:
    """Indented JSON with every list of plain values on one line (the per-run lists stay small)."""
    import re

    text = json.dumps(data, indent=1)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r"\s*\n\s*", " ", m.group(1)) + "]", text)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + "\n")


# ============================================================================================
# run
# ============================================================================================
def _scenario(noise_mm: float, orientation_deg: float):
    from ur10fd.config.build import build_scenario
    from ur10fd.config.compose import compose_config

    cfg = compose_config("evaluate", ["checkpoint=workspace", f"freq={HZ:g}", "trajectory=random",
                                      "measurement=noisy", f"measurement.position_mm={noise_mm:g}",
                                      f"measurement.orientation_deg={orientation_deg:g}"])
    return build_scenario(cfg, own_motion=False)


class Evidence:
    """The per-sample evidence of one model, as the monitor's decision=cusum computes it:
    ``posterior_llr(posteriors of diagnose(), log_prior(diagnoser))``; a baseline told the noise
    and a fault size, with a uniform prior; the sequence model one causal call per motion."""

    def __init__(self, model: str, robot, noise_mm: float, orientation_deg: float):
        from ur10fd.io.checkpoint import load_diagnoser

        self.model, self.robot, self.noise, self.orient = model, robot, noise_mm, orientation_deg
        self._baselines = {}
        self.diag = None if model in BASELINES else load_diagnoser(model)
        self.sequence = bool(getattr(self.diag, "sequence", False))

    def diagnoser(self, size_deg: float):
        if self.diag is not None:
            return self.diag
        if size_deg not in self._baselines:
            from ur10fd.learn.baselines import make_baseline

            self._baselines[size_deg] = make_baseline(self.model, self.robot, position_mm=self.noise,
                                                      orientation_deg=self.orient, fault_deg=size_deg, window=1)
        return self._baselines[size_deg]

    def source(self, size_deg: float) -> str:
        return str(self.diagnoser(size_deg).source)

    def prior(self, size_deg: float):
        from ur10fd.jobs.alarms import log_prior

        return log_prior(self.diagnoser(size_deg), DOF + 1)

    def llr(self, samples: list, size_deg: float):
        """(N, dof) float64 evidence of the plant's sample batches ``samples`` (motions), in order."""
        import numpy as np
        import torch

        from ur10fd.online.decision import posterior_llr

        d = self.diagnoser(size_deg)
        prior = self.prior(size_deg)

        def post(q, pose, t):
            out = d.diagnose(q, pose, t)
            return (out["posteriors"] if isinstance(out, dict) else out).numpy()

        if self.sequence:  # causal over one motion: one call per motion
            return np.concatenate([posterior_llr(post(s.q_cmd_rad, s.pose, s.t_s), prior) for s in samples])
        q = torch.cat([s.q_cmd_rad for s in samples])
        pose = torch.cat([s.pose for s in samples])
        t = torch.cat([s.t_s for s in samples])
        return posterior_llr(post(q, pose, t), prior)


def _noise_index(noise_mm: float) -> int:
    return [n for n, _ in NOISES].index(noise_mm)


def healthy_stream(ev: Evidence, sc, seed0: int, noise_mm: float, hours: float) -> tuple:
    """(N, dof) evidence of ``hours`` of healthy motions back to back (motion k: ``resample(seed0 + k)``,
    its measurement noise from generator seed ``8 (seed0 + k) + noise index``), and what it was made of."""
    import numpy as np
    import torch

    t0 = time.perf_counter()
    plant, traj = sc.plant(), sc.trajectory
    none = torch.zeros(1, DOF, dtype=torch.bool)
    need, seconds, k, parts, batch = hours * 3600.0, 0.0, 0, [], []
    chunk = 1 if ev.sequence else CHUNK_MOTIONS
    while seconds < need:
        s = plant.along(traj.resample(seed0 + k), HZ, none,
                        torch.Generator().manual_seed(8 * (seed0 + k) + _noise_index(noise_mm)))
        batch.append(s)
        seconds += len(s) / HZ
        k += 1
        if len(batch) >= chunk or seconds >= need:
            parts.append(ev.llr(batch, FIT_BASELINE_DEG))
            batch = []
    llr = np.concatenate(parts)
    made = {"seed_first": seed0, "motions": k, "samples": int(llr.shape[0]), "hours": seconds / 3600.0,
            "seconds": round(time.perf_counter() - t0, 2)}
    return llr, made


def excursion_profile(llr) -> dict:
    """The excursions of the un-renewed statistic max_j S_j of the evidence (N, dof) of one stream:
    how many, the longest (s), and the fraction of samples where it is above 0."""
    import numpy as np

    s = np.zeros(llr.shape[1])
    n_exc, longest, cur, above = 0, 0, 0, 0
    for a in range(0, llr.shape[0], 1 << 16):
        c = np.cumsum(llr[a:a + (1 << 16)], axis=0) + s
        S = c - np.minimum(np.minimum.accumulate(c, axis=0), 0.0)
        s = S[-1].copy()
        z = S.max(axis=1) > 0
        above += int(z.sum())
        if not z.any():
            longest, cur = max(longest, cur), 0
            continue
        d = np.diff(np.concatenate(([0], z.astype(np.int8), [0])))
        runs = (np.nonzero(d == -1)[0] - np.nonzero(d == 1)[0]).tolist()
        new = len(runs)
        if z[0] and cur:  # the excursion carried in from the chunk before
            runs[0] += cur
            new -= 1
        n_exc += new
        cur, finished = (runs[-1], runs[:-1]) if z[-1] else (0, runs)
        if finished:
            longest = max(longest, max(finished))
    longest = max(longest, cur)
    return {"excursions": n_exc, "longest_excursion_s": longest / HZ, "fraction_above_0": above / max(1, llr.shape[0])}


def evidence_stats(llr) -> dict:
    """What the healthy evidence looks like: is it degenerate (never positive, drifting, at the floor)?"""
    import numpy as np

    best = llr.max(axis=1)
    return {"mean": float(llr.mean()), "max": float(llr.max()), "min": float(llr.min()),
            "samples_positive": int((best > 0).sum()),
            "values_at_floor": int((np.abs(llr) >= FLOOR_NATS - 1e-6).sum()), **excursion_profile(llr)}


def bound_threshold(rate_per_hour: float) -> float:
    """Wald-Lorden: a CUSUM on exact log-likelihood ratios (E0[exp(llr) | past] = 1) alarms at most
    exp(-h) times per sample per statistic on healthy data; the dof statistics together at most
    ``rate`` per hour for h = ln(dof x HZ x 3600 / rate)."""
    return math.log(DOF * HZ * 3600.0 / rate_per_hour)


def bound_rate(h: float) -> float:
    return DOF * HZ * 3600.0 * math.exp(-h)


def delay_design(p: int, runs: int) -> dict:
    """Delay run p (0 .. 6 x runs - 1 per size): its joint, sign, onset (s) and first motion seed."""
    import numpy as np

    rng = np.random.default_rng([22, 3, p])
    return {"joint": p // runs + 1, "sign": 1.0 if (p % runs) % 2 == 0 else -1.0,
            "onset_s": float(rng.uniform(*PREFIX_S)), "seed0": DELAY_SEED + 10 * p}


def delay_runs(ev: Evidence, sc, noise_mm: float, size_deg: float, runs: int) -> dict:
    """The evidence (B, T, dof) of the delay runs at one onset size, with their onset sample and the
    run clock: motions of seeds seed0, seed0 + 1, .. back to back, cut at RUN_S; the first with the
    offset from onset_s, any next one with it from its start."""
    import numpy as np
    import torch

    from ur10fd.sim.faults import Offset
    from ur10fd.sim.plant import Plant

    T = int(round(RUN_S * HZ))
    si, ni = SIZES_DEG.index(size_deg), _noise_index(noise_mm)
    samples, onset_idx, clocks, designs = [], [], [], []
    for p in range(DOF * runs):
        d = delay_design(p, runs)
        mask = torch.zeros(1, DOF, dtype=torch.bool)
        mask[0, d["joint"] - 1] = True
        parts, n, m, clock, t_end = [], 0, 0, [], 0.0
        while n < T:
            fault = Offset(offset_deg=d["sign"] * size_deg, onset_s=d["onset_s"] if m == 0 else 0.0)
            s = Plant(sc.robot, fault, sc.measurement).along(
                sc.trajectory.resample(d["seed0"] + m), HZ, mask,
                torch.Generator().manual_seed(((d["seed0"] + m) * 8 + ni) * 4 + si))
            if m == 0:
                onset_idx.append(int(torch.nonzero(s.mask[:, d["joint"] - 1])[0]))
            clock.append(s.t_s + t_end)
            t_end = float(clock[-1][-1]) + 1.0 / HZ
            parts.append(s)
            n += len(s)
            m += 1
        samples.append(parts)
        clocks.append(torch.cat(clock)[:T].numpy())
        designs.append({**d, "motions": m})
    if ev.sequence:
        llr = [ev.llr(parts, size_deg)[:T] for parts in samples]
    else:
        flat = ev.llr([s for parts in samples for s in parts], size_deg)
        llr, at = [], 0
        for parts in samples:
            llr.append(flat[at:at + T])
            at += sum(len(s) for s in parts)
    return {"llr": np.stack(llr), "onset_index": np.array(onset_idx), "clock": np.stack(clocks),
            "designs": designs}


def first_alarms(llr, onset_index, h: float) -> tuple:
    """Per run: the first alarm at or after its onset (-1: none), its joint, and the alarms before the
    onset; the CUSUM from the run's start, restarted from 0 after each alarm (renewal). ``h`` = 0:
    the limit h -> 0+, where the statistic is 0 before every sample and a sample alarms when some
    joint's llr is positive (the joint: the largest)."""
    import numpy as np
    import torch

    from ur10fd.online.change import cusum_batch

    B, T, _ = llr.shape
    if h == 0.0:
        pos = llr.max(axis=2) > 0
        t = np.arange(T)[None, :]
        pre = (pos & (t < onset_index[:, None])).sum(axis=1)
        after = pos & (t >= onset_index[:, None])
        alarm = np.where(after.any(axis=1), after.argmax(axis=1), -1)
        joint = np.where(alarm >= 0, llr[np.arange(B), np.maximum(alarm, 0)].argmax(axis=1) + 1, 0)
        return alarm, joint, pre
    out = cusum_batch(torch.from_numpy(llr), h)
    alarm, joint = out["alarm"].numpy().copy(), out["joint"].numpy().copy()
    pre = np.zeros(B, dtype=np.int64)
    for b in np.nonzero((alarm >= 0) & (alarm < onset_index))[0]:
        start, a, j = 0, int(alarm[b]), int(joint[b])
        while a >= 0 and start + a < onset_index[b]:
            pre[b] += 1
            start += a + 1
            if start >= T:
                a = -1
                break
            o = cusum_batch(torch.from_numpy(llr[b, start:]), h)
            a, j = int(o["alarm"]), int(o["joint"])
        alarm[b], joint[b] = (start + a, j) if a >= 0 else (-1, 0)
    return alarm, joint, pre


def _delays(runs: dict, h: float, **extra) -> dict:
    alarm, joint, pre = first_alarms(runs["llr"], runs["onset_index"], h)
    onset_s = [d["onset_s"] for d in runs["designs"]]
    ms = [None if a < 0 else round((float(runs["clock"][b, a]) - onset_s[b]) * 1000.0, 4)  # 0.1 us
          for b, a in enumerate(alarm)]
    return {"h": h, **extra, "delay_ms": ms, "alarm_index": [int(a) for a in alarm],
            "joint": [int(j) for j in joint], "pre_onset_alarms": [int(x) for x in pre]}


def _drifts(stats: dict) -> bool:
    return stats["longest_excursion_s"] > MAX_EXCURSION_S


def _drift_line(stats: dict) -> str:
    return (f"not fitted: the healthy statistic stays above 0 for {stats['longest_excursion_s']:.0f} s at a stretch "
            f"({100 * stats['fraction_above_0']:.1f} % of the time; mean LLR {stats['mean']:+.3g} nats): the evidence "
            "drifts up on healthy motion, so its alarms come every h / drift samples, not from rare excursions "
            f"(the exact excursion count would simulate that excursion sample by sample; refused above "
            f"{MAX_EXCURSION_S:g} s)")


def run_unit(model: str, noise_mm: float, orientation_deg: float, settings: dict) -> dict:
    """Everything of one (model, noise): FIT, the fitted thresholds, TEST, the delay runs."""
    import numpy as np
    import torch

    from ur10fd.online.change import renewal_alarm_counts, threshold_for_rate

    torch.set_flush_denormal(True)
    torch.set_num_threads(1)
    t_unit = time.perf_counter()
    sc = _scenario(noise_mm, orientation_deg)
    ev = Evidence(model, sc.robot, noise_mm, orientation_deg)
    seq = ev.sequence
    fit_h = settings["seq_fit_hours" if seq else "fit_hours"]
    test_h = settings["seq_test_hours" if seq else "test_hours"]
    out = {"model": model, "noise_mm": noise_mm, "orientation_deg": orientation_deg, "sequence": seq,
           "sources": {f"{s:g}": ev.source(s) for s in (SIZES_DEG if model in BASELINES else SIZES_DEG[:1])},
           "log_prior": [float(x) for x in ev.prior(FIT_BASELINE_DEG)], "timing_s": {}}
    # FIT
    fit_llr, made = healthy_stream(ev, sc, FIT_SEED, noise_mm, fit_h)
    out["fit"] = {**made, "evidence": evidence_stats(fit_llr), "fits": {}}
    t0 = time.perf_counter()
    fits = {}
    for key, rate in RATES:
        if _drifts(out["fit"]["evidence"]):
            out["fit"]["fits"][key] = {"refused": _drift_line(out["fit"]["evidence"])}
            continue
        try:
            f = threshold_for_rate(torch.from_numpy(fit_llr[None]), HZ, rate)
        except ValueError as exc:
            out["fit"]["fits"][key] = {"refused": " ".join(str(exc).split())}
            continue
        fits[key] = f
        out["fit"]["fits"][key] = f.as_dict()
    out["timing_s"]["fit_thresholds"] = round(time.perf_counter() - t0, 2)
    del fit_llr
    # TEST
    test_llr, made = healthy_stream(ev, sc, TEST_SEED, noise_mm, test_h)
    stats = evidence_stats(test_llr)
    out["test"] = {**made, "evidence": stats, "thresholds": {"fit": {}, "zero": {"0+": {
        "h": 0.0, "alarms": stats["samples_positive"]}}}, "curve": None}
    t0 = time.perf_counter()
    x = torch.from_numpy(test_llr[None])
    if fits and not _drifts(stats):
        keys = [k for k, _ in RATES if k in fits]
        counts = renewal_alarm_counts(x, [fits[k].h for k in keys])
        out["test"]["thresholds"]["fit"] = {k: {"h": fits[k].h, "alarms": int(c)} for k, c in zip(keys, counts)}
        lo = min(float(f.thresholds[0]) for f in fits.values())
        hi = max(max(f.h for f in fits.values()), max(float(f.thresholds[-1]) for f in fits.values())) * 1.05
        grid = np.linspace(lo, hi, CURVE_POINTS)
        out["test"]["curve"] = {"thresholds": [float(v) for v in grid],
                                "alarms": [int(c) for c in renewal_alarm_counts(x, grid)]}
    bound = model == "bayes" and not _drifts(stats)
    if bound:
        hs = [bound_threshold(r) for _, r in RATES]
        out["test"]["thresholds"]["bound"] = {k: {"h": h, "alarms": int(c)} for (k, _), h, c in
                                              zip(RATES, hs, renewal_alarm_counts(x, hs))}
    out["timing_s"]["test_counts"] = round(time.perf_counter() - t0, 2)
    # DELAY runs
    t0 = time.perf_counter()
    runs_n = settings["runs_per_cell"]
    out["delays"] = {"runs_per_cell": runs_n, "run_samples": int(round(RUN_S * HZ)), "sizes": {}}
    for size in SIZES_DEG:
        runs = delay_runs(ev, sc, noise_mm, size, runs_n)
        th = out["test"]["thresholds"]
        cell = {"runs": [{"joint": d["joint"], "sign": d["sign"], "onset_s": d["onset_s"], "motions": d["motions"],
                          "onset_index": int(i)} for d, i in zip(runs["designs"], runs["onset_index"])],
                "thresholds": {method: {k: _delays(runs, v["h"]) for k, v in th[method].items()} for method in th}}
        if size == HEADLINE_SIZE_DEG:  # the figure's curves
            if out["test"]["curve"] is not None:
                c = out["test"]["curve"]
                rates = np.maximum(np.array(c["alarms"], dtype=float) / out["test"]["hours"], 1e-300)
                lo = float(np.interp(-math.log(CURVE_TOP_RATE), -np.log(rates), np.array(c["thresholds"])))
                top = max(f.h for f in fits.values()) * 1.05
                grid = sorted(set([float(v) for v in np.linspace(lo, top, DELAY_CURVE_POINTS)]
                                  + [fits[k].h for k in fits]))
                counts = renewal_alarm_counts(x, grid)
                cell["curve"] = [_delays(runs, h, test_alarms=int(k)) for h, k in zip(grid, counts)]
            if bound:
                grid = np.linspace(bound_threshold(CURVE_TOP_RATE), bound_threshold(RATES[-1][1]), DELAY_CURVE_POINTS // 2)
                cell["bound_curve"] = [_delays(runs, float(h), bound_rate=bound_rate(float(h))) for h in grid]
        out["delays"]["sizes"][f"{size:g}"] = cell
    out["timing_s"]["delays"] = round(time.perf_counter() - t0, 2)
    out["timing_s"]["fit_stream"] = out["fit"]["seconds"]
    out["timing_s"]["test_stream"] = out["test"]["seconds"]
    out["timing_s"]["unit"] = round(time.perf_counter() - t_unit, 2)
    return out


def _unit_job(args):
    model, noise, orient, settings, path = args
    t0, c0 = time.perf_counter(), time.process_time()
    data = run_unit(model, noise, orient, settings)
    data["timing_s"]["cpu"] = round(time.process_time() - c0, 2)
    _write_json(Path(path), data)
    return model, noise, time.perf_counter() - t0, data["timing_s"]["cpu"]


#: the order the units are handed out (the longest first)
_COST = {"workspace_seq": 0, "bayes": 1, "workspace": 2, "ls": 3}


def run(out: Path = DEFAULT_RUNS, settings: dict = None, workers: int = 2, argv=None) -> float:
    import concurrent.futures as cf
    import multiprocessing as mp
    import platform

    import torch

    t0, c_main = time.perf_counter(), time.process_time()
    load0 = os.getloadavg()
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        manifest = out / "manifest.json"
        try:
            ours = json.loads(manifest.read_text()).get("made_by") == MADE_BY
        except (OSError, ValueError, AttributeError):
            ours = False
        if not ours:
            raise SystemExit(f"alarms.py run: {out} is not empty and holds no manifest.json of {MADE_BY}: "
                             "give another --out")
        shutil.rmtree(out)  # a previous run of this script: replaced whole
    out.mkdir(parents=True)
    jobs = sorted(((m, n, o, settings, str(unit_path(out, m, n))) for m in MODELS for n, o in NOISES),
                  key=lambda j: (_COST[j[0]], j[1]))
    units, cpu = {}, {}
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        for model, noise, secs, cpu_s in pool.map(_unit_job, jobs):
            units[f"{model}/{noise_key(noise)}"] = round(secs, 1)
            cpu[f"{model}/{noise_key(noise)}"] = cpu_s
            print(f"alarms.py run: {model} at {noise:g} mm done ({secs:.0f} s, {cpu_s:.0f} s of CPU; "
                  f"{time.perf_counter() - t0:.0f} s so far)", flush=True)
    wall = time.perf_counter() - t0
    _write_json(out / "manifest.json", {
        "made_by": MADE_BY, "command": "python experiments/alarms.py " + " ".join(argv or ["run"]),
        "models": list(MODELS), "shipped": list(SHIPPED), "noises": [list(x) for x in NOISES],
        "rates": {k: r for k, r in RATES}, "sizes_deg": list(SIZES_DEG), "fit_baseline_deg": FIT_BASELINE_DEG,
        "sample_hz": HZ, "seeds": {"fit": FIT_SEED, "test": TEST_SEED, "delay": DELAY_SEED},
        **settings, "prefix_s": list(PREFIX_S), "run_s": RUN_S,
        "headline": {"noise_mm": HEADLINE_NOISE_MM, "size_deg": HEADLINE_SIZE_DEG},
        "wall_time_s": round(wall, 1), "unit_seconds": units, "unit_cpu_seconds": cpu,
        "cpu_time_s": round(sum(cpu.values()) + time.process_time() - c_main, 1), "workers": workers,
        "threads_per_worker": 1,
        "load_average_before": [round(x, 2) for x in load0],
        "load_average_after": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count(),
        "torch": torch.__version__, "python": platform.python_version()})
    return wall


# ============================================================================================
# report: read and check the saved files
# ============================================================================================
METHODS = ("fit", "bound", "zero")  # the thresholds: fitted for a rate, bayes's Wald-Lorden bound, h -> 0+
EVIDENCE_KEYS = ("mean", "max", "min", "longest_excursion_s", "fraction_above_0")
EVIDENCE_COUNTS = ("samples_positive", "values_at_floor", "excursions")


def _load(path: Path) -> dict:
    if not path.is_file():
        raise RunFileError(path, "missing (run python experiments/alarms.py run)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RunFileError(path, f"not valid JSON ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise RunFileError(path, f"not a JSON object (a {type(data).__name__})")
    return data


def _get(data, path: Path, *keys, kind=(int, float)):
    x = data
    for k in keys:
        if isinstance(x, list) and isinstance(k, int) and 0 <= k < len(x):
            x = x[k]
            continue
        if not isinstance(x, dict) or k not in x:
            raise RunFileError(path, f"has no {'.'.join(map(str, keys))}")
        x = x[k]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if (isinstance(x, bool) and bool not in kinds) or not isinstance(x, kinds):
        raise RunFileError(path, f"{'.'.join(map(str, keys))} is {str(x)[:60]!r}, not a "
                                 f"{' or '.join(k.__name__ for k in kinds)}")
    if isinstance(x, float) and not math.isfinite(x):
        raise RunFileError(path, f"{'.'.join(map(str, keys))} is {x!r}, not finite")
    return x


def _count(data, path, *keys) -> int:
    v = _get(data, path, *keys, kind=int)
    if v < 0:
        raise RunFileError(path, f"{'.'.join(map(str, keys))} is {v}, a count below 0")
    return v


def _positive(data, path, *keys) -> float:
    v = _get(data, path, *keys)
    if not v > 0:
        raise RunFileError(path, f"{'.'.join(map(str, keys))} is {v!r}, not > 0")
    return float(v)


def _check_delays(d, path: Path, where: str, n: int, T: int) -> None:
    """The per-run lists of one threshold's delays (``d``, found at ``where`` in the file), checked."""
    if not isinstance(d, dict):
        raise RunFileError(path, f"{where} is not an object")
    h = d.get("h")
    if isinstance(h, bool) or not isinstance(h, (int, float)) or not math.isfinite(h) or h < 0:
        raise RunFileError(path, f"{where}.h is {h!r}, not a threshold >= 0")
    for key in ("delay_ms", "alarm_index", "joint", "pre_onset_alarms"):
        v = d.get(key)
        if not isinstance(v, list) or len(v) != n:
            raise RunFileError(path, f"{where}.{key} must be a list of {n} runs")
        for i, x in enumerate(v):
            if key == "delay_ms":
                ok = x is None or (isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x))
            else:
                ok = isinstance(x, int) and not isinstance(x, bool)
            if not ok:
                raise RunFileError(path, f"{where}.{key}[{i}] is {str(x)[:40]!r}, not "
                                         f"{'a number or null' if key == 'delay_ms' else 'an integer'}")
    for i, (ms, a, j, pre) in enumerate(zip(d["delay_ms"], d["alarm_index"], d["joint"], d["pre_onset_alarms"])):
        if (ms is None) != (a < 0) or (ms is not None and ms < 0) or a >= T or not 0 <= j <= DOF or pre < 0:
            raise RunFileError(path, f"{where} run {i}: delay {ms!r}, alarm {a}, joint {j}, pre-onset {pre} "
                                     "do not make a run")


def read_unit(path: Path, man: dict) -> dict:
    """One (model, noise) file, checked: everything the report uses."""
    from ur10fd.online.change import ThresholdFit

    d = _load(path)
    _get(d, path, "model", kind=str)
    for key in ("noise_mm", "orientation_deg"):
        _positive(d, path, key)
    for part in ("fit", "test"):
        for key in ("motions", "samples"):
            _count(d, path, part, key)
        _positive(d, path, part, "hours")
        for key in EVIDENCE_KEYS:
            _get(d, path, part, "evidence", key)
        for key in EVIDENCE_COUNTS:
            _count(d, path, part, "evidence", key)
    fitted = []
    for key in man["rates"]:
        f = _get(d, path, "fit", "fits", key, kind=dict)
        if "refused" in f:
            _get(d, path, "fit", "fits", key, "refused", kind=str)
            continue
        try:
            ThresholdFit.from_dict(f)
        except ValueError as exc:
            raise RunFileError(path, f"fit.fits.{key}: {exc}") from None
        fitted.append(key)
    th = _get(d, path, "test", "thresholds", kind=dict)
    if set(th) - set(METHODS) or "fit" not in th or "zero" not in th:
        raise RunFileError(path, f"test.thresholds has the methods {sorted(th)}, not fit and zero (and bound)")
    if list(th["fit"]) not in ([], fitted):
        raise RunFileError(path, f"test.thresholds.fit has {list(th['fit'])}, not the fitted rates {fitted}")
    if list(th["zero"]) != ["0+"] or ("bound" in th and list(th["bound"]) != list(man["rates"])):
        raise RunFileError(path, "test.thresholds.zero must hold 0+ and .bound every rate")
    for method, keys in th.items():
        for key in keys:
            _get(d, path, "test", "thresholds", method, key, "h")
            _count(d, path, "test", "thresholds", method, key, "alarms")
    if d["test"].get("curve") is not None:
        ts = _get(d, path, "test", "curve", "thresholds", kind=list)
        al = _get(d, path, "test", "curve", "alarms", kind=list)
        if len(ts) != len(al) or not ts:
            raise RunFileError(path, "test.curve.thresholds and .alarms must be two lists of the same length")
        for i in range(len(ts)):
            _positive(d, path, "test", "curve", "thresholds", i)
            _count(d, path, "test", "curve", "alarms", i)
    n = DOF * _count(d, path, "delays", "runs_per_cell")
    T = _count(d, path, "delays", "run_samples")
    for s in man["sizes_deg"]:
        sk = f"{s:g}"
        runs = _get(d, path, "delays", "sizes", sk, "runs", kind=list)
        if len(runs) != n:
            raise RunFileError(path, f"delays.sizes.{sk}.runs has {len(runs)} runs, not {n}")
        for i in range(n):
            j = _count(d, path, "delays", "sizes", sk, "runs", i, "joint")
            if not 1 <= j <= DOF:
                raise RunFileError(path, f"delays.sizes.{sk}.runs[{i}].joint is {j}, not a joint 1..{DOF}")
            _count(d, path, "delays", "sizes", sk, "runs", i, "onset_index")
            _positive(d, path, "delays", "sizes", sk, "runs", i, "onset_s")
        for method, keys in th.items():
            for key in keys:
                _check_delays(_get(d, path, "delays", "sizes", sk, "thresholds", method, key, kind=dict), path,
                              f"delays.sizes.{sk}.thresholds.{method}.{key}", n, T)
        for name, extra in (("curve", "test_alarms"), ("bound_curve", "bound_rate")):
            if name in d["delays"]["sizes"][sk]:
                curve = _get(d, path, "delays", "sizes", sk, name, kind=list)
                for i in range(len(curve)):
                    _get(d, path, "delays", "sizes", sk, name, i, extra)
                    _check_delays(curve[i], path, f"delays.sizes.{sk}.{name}[{i}]", n, T)
    return d


def read_runs(runs: Path) -> dict:
    runs = Path(runs)
    man_path = runs / "manifest.json"
    man = _load(man_path)
    if man.get("made_by") != MADE_BY:
        raise RunFileError(man_path, f"made_by is {man.get('made_by')!r}, not {MADE_BY}")
    if (man.get("models") != list(MODELS) or man.get("noises") != [list(x) for x in NOISES]
            or man.get("rates") != {k: r for k, r in RATES} or man.get("sizes_deg") != list(SIZES_DEG)):
        raise RunFileError(man_path, "its models, noises, rates or sizes are not this script's")
    for key in ("wall_time_s", "cpu_time_s", "fit_hours", "test_hours", "seq_fit_hours", "seq_test_hours",
                "sample_hz", "run_s"):
        _positive(man, man_path, key)
    for key in ("runs_per_cell", "workers", "threads_per_worker", "cpus"):
        _count(man, man_path, key)
    for key in ("load_average_before", "load_average_after", "prefix_s"):
        _get(man, man_path, key, kind=list)
        _get(man, man_path, key, 0)
    _get(man, man_path, "prefix_s", 1)
    _get(man, man_path, "unit_seconds", kind=dict)
    _get(man, man_path, "unit_cpu_seconds", kind=dict)
    _get(man, man_path, "command", kind=str)
    for key in ("fit", "test", "delay"):
        _count(man, man_path, "seeds", key)
    units = {}
    for m in MODELS:
        for n, _ in NOISES:
            p = unit_path(runs, m, n)
            u = read_unit(p, man)
            if u["model"] != m or u["noise_mm"] != n:
                raise RunFileError(p, f"holds {u['model']} at {u['noise_mm']} mm, not {m} at {n:g} mm")
            units[(m, n)] = u
    return {"path": str(runs), "manifest": man, "units": units}


# ============================================================================================
# report: numbers
# ============================================================================================
def quantile(values: list, q: float) -> float:
    """The q-quantile of runs' delays, misses (None) as +inf: the smallest value with at least
    q x n of the values at or below it (``sorted[ceil(q n) - 1]``)."""
    xs = sorted(math.inf if v is None else float(v) for v in values)
    return xs[max(0, math.ceil(q * len(xs) - 1e-9) - 1)]


def poisson_interval(k: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Garwood) central interval of a Poisson mean from a count k."""
    from scipy.stats import chi2

    a = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(chi2.ppf(a, 2 * k)) / 2.0
    return lo, float(chi2.ppf(1.0 - a, 2 * k + 2)) / 2.0


def fit_of(u: dict, rate: str):
    """The ThresholdFit of a unit at a rate, or None (refused)."""
    from ur10fd.online.change import ThresholdFit

    f = u["fit"]["fits"][rate]
    return None if "refused" in f else ThresholdFit.from_dict(f)


def measured(u: dict, method: str, key: str):
    """(alarms, hours, rate, lo, hi) on TEST at a threshold, or None."""
    at = u["test"]["thresholds"].get(method, {}).get(key)
    if at is None:
        return None
    k, hours = at["alarms"], u["test"]["hours"]
    lo, hi = poisson_interval(k)
    return k, hours, k / hours, lo / hours, hi / hours


def delay_summary(cell: dict, d: dict) -> tuple:
    """(median ms, p95 ms, missed, runs, runs with a false alarm before the onset, runs whose first alarm
    after the onset named another joint) of one threshold's runs ``d`` in a size's ``cell``."""
    ms = d["delay_ms"]
    wrong = sum(1 for r, j, v in zip(cell["runs"], d["joint"], ms) if v is not None and j != r["joint"])
    return (quantile(ms, 0.5), quantile(ms, 0.95), sum(v is None for v in ms), len(ms),
            sum(1 for x in d["pre_onset_alarms"] if x > 0), wrong)


def pooled(u: dict, size: float, method: str, key: str):
    """:func:`delay_summary` pooled over the joints at one onset size, or None (no such threshold)."""
    cell = u["delays"]["sizes"][f"{size:g}"]
    d = cell["thresholds"].get(method, {}).get(key)
    return None if d is None else delay_summary(cell, d)


def reference(u: dict, key: str):
    """bayes's threshold for a rate on these runs: its fit where it has one, else its bound: (method, h)."""
    if key in u["test"]["thresholds"]["fit"]:
        return "fit", u["test"]["thresholds"]["fit"][key]["h"]
    if key in u["test"]["thresholds"].get("bound", {}):
        return "bound", u["test"]["thresholds"]["bound"][key]["h"]
    return None, None


def tail_check(f):
    """(h, FIT's measured rate, the fitted tail's rate) at the highest threshold of FIT's curve with at least
    3 alarms, or None: how well one exponential describes the measured tail it was fitted to."""
    pts = [(h, r) for h, r in zip(f.thresholds, f.rates) if r * f.hours >= 3 - 1e-9]
    if not pts or not math.isfinite(f.slope):
        return None
    h, r = pts[-1]
    return h, r, extrapolated_rate(f, h)


def extrapolated_rate(fit, h: float) -> float:
    """The FIT tail's false alarms per hour at h: rate(u) exp(slope (h - u))."""
    return fit.tail_alarms / fit.hours * math.exp(fit.slope * (h - fit.tail_start))


def curve_points(u: dict) -> list:
    """The figure's points of a unit at the headline size, each (kind, h, FA/h, median ms, p95 ms); kind
    ``TEST`` (measured on TEST, >= 10 alarms), ``TEST, few`` (1 to 9 alarms), ``extrap.`` (no alarm on
    TEST: FIT's tail), ``bound`` (bayes's Wald-Lorden bound on the rate), ``0+`` (h -> 0+: TEST's samples
    with a positive LLR per hour)."""
    cell = u["delays"]["sizes"][f"{HEADLINE_SIZE_DEG:g}"]
    tail = next((f for f in (fit_of(u, k) for k in reversed(list(u["fit"]["fits"]))) if f is not None), None)
    out = []
    for c in cell.get("curve", []):
        k = c["test_alarms"]
        if k > 0 or tail is None or not math.isfinite(tail.slope):
            kind, fa = ("TEST" if k >= 10 else "TEST, few"), k / u["test"]["hours"]
        else:
            kind, fa = "extrap.", extrapolated_rate(tail, c["h"])
        out.append((kind, c["h"], fa, quantile(c["delay_ms"], 0.5), quantile(c["delay_ms"], 0.95)))
    for c in cell.get("bound_curve", []):
        out.append(("bound", c["h"], c["bound_rate"], quantile(c["delay_ms"], 0.5), quantile(c["delay_ms"], 0.95)))
    z = cell["thresholds"]["zero"]["0+"]
    out.append(("0+", 0.0, u["test"]["thresholds"]["zero"]["0+"]["alarms"] / u["test"]["hours"],
                quantile(z["delay_ms"], 0.5), quantile(z["delay_ms"], 0.95)))
    return out


def vacuous(f) -> bool:
    """A measured fit below every excursion's peak with fewer alarms than the rate allows: every threshold
    gives at most the chosen rate, and the smallest h > 0 (what ``threshold_for_rate`` picks) is in effect
    h -> 0+."""
    return (not f.extrapolated and f.h < f.thresholds[0]
            and f.alarms < f.false_alarms_per_hour * f.hours)


def status(u: dict) -> str:
    """``fitted`` (every chosen rate has a threshold, not :func:`vacuous`), ``partly`` or the kind of
    degenerate evidence: ``never`` (no healthy sample with a positive LLR), ``rare`` (too few excursions),
    ``drift``."""
    n_fit = sum(f is not None and not vacuous(f) for f in (fit_of(u, k) for k in u["fit"]["fits"]))
    if n_fit == len(u["fit"]["fits"]):
        return "fitted"
    if n_fit:
        return "partly"
    e = [u["fit"]["evidence"], u["test"]["evidence"]]
    if any(x["longest_excursion_s"] > MAX_EXCURSION_S for x in e):
        return "drift"
    return "never" if not any(x["samples_positive"] for x in e) else "rare"


# ============================================================================================
# report: text
# ============================================================================================
def _ms(x: float, run_ms: float) -> str:
    return f"> {run_ms:.0f}" if math.isinf(x) else f"{x:.1f}"


def _rate(x: float) -> str:
    return "0" if x == 0 else f"{x:.3g}"


def _chosen(r: float) -> str:
    return {1.0: "1 per hour", 0.125: "1 per 8 h"}.get(r, "1 per week")


def _span(xs) -> str:
    lo, hi = min(xs), max(xs)
    return f"{lo:.2f}" if f"{lo:.2f}" == f"{hi:.2f}" else f"{lo:.2f}-{hi:.2f}"


def _h(h: float) -> str:
    return f"{h:.3f}" if h >= 0.001 else f"{h:.2g}"


def _fit_cell(f) -> str:
    if vacuous(f):
        return (f"fit, in effect h -> 0+: at every threshold the FIT stream gives fewer alarms than the rate allows "
                f"({f.alarms} in {f.hours:.2f} h, {f.false_alarms_per_hour * f.hours:.3g} allowed), and "
                "`threshold_for_rate` returns the smallest h > 0 it brackets")
    if f.extrapolated:
        return f"fit, extrapolated (tail slope {f.slope:.3g} /nat, {f.tail_alarms} alarms above {f.tail_start:.3g})"
    return f"fit, measured ({f.alarms} alarms in {f.hours:.2f} h)"


def _n(k: int, word: str) -> str:
    return f"{k} {word}{'' if k == 1 else 's'}"


def _fit_kinds(units) -> str:
    """How the fitted thresholds were found, counted."""
    fits = [f for u in units.values() for f in (fit_of(u, k) for k in u["fit"]["fits"]) if f is not None]
    ext = [f for f in fits if f.extrapolated]
    rates = sorted({f.false_alarms_per_hour for f in fits if not f.extrapolated}, reverse=True)
    return (f"Of the {len(fits)} fitted thresholds {len(ext)} are extrapolated"
            + (f" and {len(fits) - len(ext)} measured (at {', '.join(_chosen(r) for r in rates)})" if rates else "")
            + ": a chosen rate needs 10 / rate hours of FIT to be measured.")


def _seq_hours(man: dict, units) -> list:
    seq = (_hours(units, "workspace_seq", "fit"), _hours(units, "workspace_seq", "test"))
    if man["seq_test_hours"] >= 10 and (man["seq_fit_hours"], man["seq_test_hours"]) == (man["fit_hours"],
                                                                                        man["test_hours"]):
        return [f"- **Hours**: every model, `workspace_seq` included, has the same FIT and TEST hours; TEST is at "
                f"least the issue's 10 h per row ({_span(seq[1])} h for `workspace_seq`)."]
    return [f"- **`workspace_seq`'s hours** ({_span(seq[0])} h FIT, {_span(seq[1])} h TEST): fewer than the other "
            "models', for the run's 20-minute budget on two cores (its `diagnose()` costs about twice `workspace`'s "
            "per sample: the evidence features and a 32-sample window)"
            + (", below the issue's 10 h of TEST." if man["seq_test_hours"] < 10 else ".")]


def _hours(units, m: str, part: str) -> list:
    return [units[(m, n)][part]["hours"] for n, _ in NOISES]


def _degenerate_line(u: dict) -> str:
    """Why a unit has no fitted threshold, in a sentence from its numbers."""
    st = status(u)
    e = [u["fit"]["evidence"], u["test"]["evidence"]]
    hours = u["fit"]["hours"] + u["test"]["hours"]
    if st == "never":
        return (f"no healthy sample in {hours:.1f} h has a positive LLR (the largest is {max(x['max'] for x in e):.3g} "
                "nats): the statistic never leaves 0, there is no false alarm at any threshold to count, and "
                "`threshold_for_rate` refuses")
    if st == "drift":
        x = max(e, key=lambda x: x["longest_excursion_s"])
        return (f"the evidence drifts up on healthy motion (mean LLR {x['mean']:+.3g} nats per joint and sample; the "
                f"statistic above 0 {100 * x['fraction_above_0']:.1f} % of the time, for up to "
                f"{x['longest_excursion_s']:.0f} s at a stretch): false alarms every h / drift samples, no rate below "
                "one per hour at any useful threshold")
    from ur10fd.online.change import MIN_TAIL_EXCURSIONS

    n, k = sum(x["samples_positive"] for x in e), u["fit"]["evidence"]["excursions"]
    per_hour = sum(x["excursions"] for x in e) / hours
    need = (f"; at the {per_hour:.2g} excursions per hour FIT and TEST show, {MIN_TAIL_EXCURSIONS + 1} would take "
            f"about {(MIN_TAIL_EXCURSIONS + 1) / per_hour:.0f} h of FIT" if per_hour > 0 else "")
    return (f"only {_n(n, 'healthy sample')} in {hours:.1f} h {'has' if n == 1 else 'have'} a positive LLR "
            f"({_n(k, 'excursion')} in FIT): too few to measure or extrapolate a rate (`threshold_for_rate`: \""
            f"{next(f['refused'] for f in u['fit']['fits'].values() if 'refused' in f)[:160]}\"){need}")


def make_report(runs_dir: Path = DEFAULT_RUNS) -> str:
    runs = read_runs(runs_dir)
    man, units = runs["manifest"], runs["units"]
    run_ms = man["run_s"] * 1000.0
    rates = list(man["rates"].items())
    per_size = DOF * man["runs_per_cell"]
    lines = [
        "# The CUSUM alarm's operating characteristic (issue 22, item 3)", "",
        f"Generated by `python experiments/alarms.py report` from the runs saved below `experiments/runs_alarms` "
        f"(made by `{man['command']}`: {man['wall_time_s']:.0f} s wall time, {man['cpu_time_s']:.0f} s of CPU in "
        f"{man['workers']} processes; see Run time). Every number "
        "below comes from those files; none is typed. The figure `experiments/figures/alarms_oc.png` is drawn from "
        "the same files.", "",
        "## How the runs were made", "",
        "- **Evidence**: per sample the log-likelihood ratios of \"joint j faulty\" against \"no fault\" that the "
        "monitor's `decision=cusum` sums: `ur10fd.online.decision.posterior_llr(posteriors, log_prior)` on the "
        "posteriors of `diagnose()` (floored at 1e-300), `log_prior` as `ur10fd.jobs.alarms.log_prior` gives it: "
        "uniform for all four (the shipped checkpoints store no posterior calibration, so their posteriors are the "
        "networks' own softmax, T = 1). Models: `workspace` (shipped, per sample), `workspace_seq` (shipped, causal "
        "over one motion: each motion is one `diagnose()` call, its posterior at sample k sees samples 0..k of that "
        "motion), and the baselines `ls` and `bayes` (`make_baseline(..., window=1)`, told the pose noise and a fault "
        f"size: {man['fit_baseline_deg']:g} deg on the healthy motions the thresholds are fitted and tested on, the "
        "onset's size on the delay runs; a uniform prior). `bayes` is the bound: the exact likelihood ratio of the "
        "simulated measurement at the told size.",
        f"- **Motions and plant**: the random trajectory family (`ur10fd.sim.motions.Random`, 5 waypoints, "
        f"minimum-jerk segments; `resample(seed)`), {man['sample_hz']:g} Hz, the nominal UR10, white Gaussian pose "
        "noise (`measurement=noisy`) of " + ", ".join(f"{n:g} mm / {o:g} deg" for n, o in man["noises"]) +
        ", through `build_scenario(compose_config(\"evaluate\", ...)).plant().along(motion, ...)`, one call per motion.",
        f"- **FIT**: healthy motions back to back as one stream (as `ur10fd.jobs.alarms.healthy_evidence` makes "
        f"it), seeds {man['seeds']['fit']} + k: {_span(_hours(units, 'workspace', 'fit'))} h per row "
        f"({_span(_hours(units, 'workspace_seq', 'fit'))} h for `workspace_seq`). `threshold_for_rate` (renewal: "
        "every statistic restarts from 0 after an alarm) fits h for each chosen rate: measured where at least 10 "
        "alarms are expected in the stream at that rate, else extrapolated along the exponential tail of the "
        "measured renewal count (the table says which, with the tail's slope). " + _fit_kinds(units),
        f"- **TEST**: other healthy motions, never seen by a fit, seeds {man['seeds']['test']} + k: "
        f"{_span(_hours(units, 'workspace', 'test'))} h per row ({_span(_hours(units, 'workspace_seq', 'test'))} h "
        "for `workspace_seq`), one stream. The false alarms at each threshold are counted exactly with renewal "
        "(`renewal_alarm_counts`); the interval is the exact (Garwood) central 95 % Poisson interval of the count, "
        "over the hours. The measured curve (threshold -> rate) on TEST is saved for the figure.",
        *_seq_hours(man, units),
        "- **Thresholds besides the fit**: `h -> 0+` (every model): the limit of a small threshold, where a sample "
        "alarms as soon as some joint's LLR is positive; its false alarms are TEST's samples with a positive LLR, and "
        "its delay is the shortest any threshold gives. No rate can be chosen there: it is what a model whose "
        "healthy evidence is never positive offers. `bound` (`bayes` only): h = ln(6 x 125 Hz x 3600 s / rate), the "
        "Wald-Lorden bound: a CUSUM on exact log-likelihood ratios (E[exp(llr)] = 1 without a fault) alarms at "
        "most exp(-h) times per sample and statistic, so the six together at most the chosen rate; a guarantee, "
        "not a fit (its true rate is lower).",
        f"- **Delay runs**: per joint and onset size ({', '.join(f'{s:g}' for s in man['sizes_deg'])} deg) "
        f"{man['runs_per_cell']} runs ({per_size} per size), each {man['run_s']:g} s of fresh healthy-family motions "
        f"(seeds {man['seeds']['delay']} + 10 p + m; the same motions for every size and model, the noise drawn "
        f"anew per size), healthy for a prefix drawn uniformly in {man['prefix_s'][0]:g}..{man['prefix_s'][1]:g} s, "
        "then a constant offset on the joint (the sign alternating over the runs) to the end. The CUSUM runs from "
        "the start of the run (the statistic carries the prefix); the delay is the time of the first alarm at or "
        "after the onset minus the onset time (the monitor's `detection_delay_s`: it includes the wait for the "
        f"first faulty sample, 0 to {1000 / man['sample_hz']:g} ms). An alarm before the onset is a false alarm "
        "(the `FA` column), after which every statistic restarts from 0 (renewal) and the run goes on; a run with no "
        "alarm after the onset within its length is missed and counts as an infinite delay (a percentile that "
        f"falls on a miss reads `> {run_ms:.0f}`). Median and 95th percentile: the smallest delay with at least half "
        "(95 %) of the runs at or below it, pooled over the six joints.",
        "- **`workspace_seq`'s evidence** is not independent from sample to sample (each posterior sums what its "
        "window has seen), so no i.i.d. formula (Siegmund's) gives its threshold; the simulated fit does not need "
        "independence: it counts this model's own statistic's alarms on healthy motions, and TEST checks them on "
        "others. Its training noise was 0.1 to 0.6 mm (0.05 mm is outside it); `workspace`'s 0 to 0.2 mm (0.5 mm is "
        "outside it).",
        "- **The baselines' fault size**: `bayes` and `ls` are told one. Their thresholds are fitted (and tested) on "
        f"the {man['fit_baseline_deg']:g} deg baseline's evidence and used unchanged for the 0.2 and 0.5 deg "
        "baselines of the delay runs. For `bayes` (an exact likelihood ratio) the rate at a threshold hardly depends "
        "on the size (the bound above holds for every size); for `ls` it may.",
        "- **Not simulated**: the tracker's noise is white, Gaussian, the same everywhere and known exactly to the "
        "baselines; no dropouts, outliers, drift, latency or clock jitter; the arm is the exact nominal UR10 (no "
        "calibration error, no commissioning); one trajectory family at one speed fraction; every fault is one "
        "joint's constant offset appearing at once (no drift, no intermittent fault), at three sizes; the monitor's "
        "streaming path (`CusumDecision`, bit for bit the batched CUSUM by its tests) is not run here.",
        "", *reading(runs), "",
        "## (a) Thresholds and false alarms on healthy motions never seen", "",
        "h (nats): the threshold; how: where it comes from (fitted on FIT by `threshold_for_rate`, measured or "
        "extrapolated; bayes's Wald-Lorden bound). TEST: the alarms in the TEST hours at that h with renewal, per "
        "hour [95 % interval], and over the chosen rate. A model whose healthy evidence gives nothing to fit has one "
        "row: why, and its false alarms at h -> 0+ (an upper bound on those at any h).", "",
        "| model | noise mm / deg | chosen rate | h, nats | how | TEST alarms / h | TEST FA/h [95 %] | TEST / chosen |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for m in MODELS:
        for n, o in NOISES:
            u = units[(m, n)]
            if status(u) not in ("fitted", "partly"):
                k, hours, v, lo, hi = measured(u, "zero", "0+")
                lines.append(f"| {m} | {n:g} / {o:g} | any | -> 0+ | not fitted: {_degenerate_line(u)} | "
                             f"{k} / {hours:.2f} | {_rate(v)} [{_rate(lo)}, {_rate(hi)}] | - |")
            for key, r in rates:
                f = fit_of(u, key)
                if f is None and status(u) == "partly":
                    lines.append(f"| {m} | {n:g} / {o:g} | {_chosen(r)} | - | not fitted: "
                                 f"{u['fit']['fits'][key]['refused']} | - | - | - |")
                if f is not None:
                    k, hours, v, lo, hi = measured(u, "fit", key)
                    lines.append(f"| {m} | {n:g} / {o:g} | {_chosen(r)} | {_h(f.h)} | {_fit_cell(f)} | "
                                 f"{k} / {hours:.2f} | {_rate(v)} [{_rate(lo)}, {_rate(hi)}] | {v / r:.2f} |")
            for key, r in rates:
                mm = measured(u, "bound", key)
                if mm is not None:
                    k, hours, v, lo, hi = mm
                    h = u["test"]["thresholds"]["bound"][key]["h"]
                    lines.append(f"| {m} | {n:g} / {o:g} | {_chosen(r)} | {h:.3f} | Wald-Lorden bound | {k} / "
                                 f"{hours:.2f} | {_rate(v)} [{_rate(lo)}, {_rate(hi)}] | {v / r:.2f} |")
    lines += ["", "## (b) Detection delay after an onset, ms (pooled over the six joints)", "",
              f"Per onset size: median / 95th percentile over the {per_size} runs; then `missed` (no alarm after the "
              "onset in the run), `FA` (runs with a false alarm before the onset) and `wrong` (runs whose first "
              "alarm after the onset named another joint), each out of the runs of the size. Threshold: `fit` for a "
              "rate, `bound` (bayes), `0+` (h -> 0+: the shortest delay any threshold gives, at the false alarms of "
              "(a)).", "",
              "| model | noise mm / deg | threshold | " + " | ".join(
                  f"{s:g} deg median / p95 | missed, FA, wrong" for s in man["sizes_deg"]) + " |",
              "| --- | --- | --- | " + " | ".join("--- | ---" for _ in man["sizes_deg"]) + " |"]
    for m in MODELS:
        for n, o in NOISES:
            u = units[(m, n)]
            rows = [("fit", k, f"fit {k}") for k, _ in rates if k in u["test"]["thresholds"]["fit"]]
            rows += [("bound", k, f"bound {k}") for k, _ in rates if k in u["test"]["thresholds"].get("bound", {})]
            rows += [("zero", "0+", "0+")]
            for method, key, label in rows:
                cells = []
                for s in man["sizes_deg"]:
                    med, p95, miss, _, fa, wrong = pooled(u, s, method, key)
                    cells += [f"{_ms(med, run_ms)} / {_ms(p95, run_ms)}", f"{miss}, {fa}, {wrong}"]
                lines.append(f"| {m} | {n:g} / {o:g} | {label} | " + " | ".join(cells) + " |")
    lines += goals(runs)
    lines += ["", "## (d) The healthy evidence", "",
              "Per-sample LLR (nats) over every joint's column, FIT and TEST together: the mean, the largest, the "
              "samples where some joint's LLR is positive (the only samples a CUSUM can rise on), the values at the "
              f"posterior floor (|LLR| = {FLOOR_NATS:.1f}: a posterior of 0 or 1 to float64), and the excursions of the "
              "un-renewed statistic (maximal runs above 0; FIT and TEST counted apart, added), the longest in s.", "",
              "| model | noise mm | hours | mean | max | samples with a positive LLR | values at the floor | excursions "
              "| longest, s | status |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for m in MODELS:
        for n, _ in NOISES:
            u = units[(m, n)]
            ef, et = u["fit"]["evidence"], u["test"]["evidence"]
            nf, nt = u["fit"]["samples"], u["test"]["samples"]
            mean = (ef["mean"] * nf + et["mean"] * nt) / (nf + nt)
            lines.append(f"| {m} | {n:g} | {u['fit']['hours'] + u['test']['hours']:.2f} | {mean:.2f} | "
                         f"{max(ef['max'], et['max']):.3g} | {ef['samples_positive'] + et['samples_positive']} | "
                         f"{ef['values_at_floor'] + et['values_at_floor']} | {ef['excursions'] + et['excursions']} | "
                         f"{max(ef['longest_excursion_s'], et['longest_excursion_s']):.3g} | {status(u)} |")
    lines += ["", "## (e) The operating characteristic curve (the figure's points)", "",
              "![median delay against false alarms per hour](figures/alarms_oc.png)", "",
              f"{HEADLINE_SIZE_DEG:g} deg onsets, per noise level (the figure: one panel each; the issue's at "
              f"{HEADLINE_NOISE_MM:g} mm), per threshold: the false "
              "alarms per hour, `TEST` measured on TEST (at least 10 alarms; `TEST, few`: 1 to 9), `extrap.` "
              "along FIT's tail where TEST has no alarm, "
              "`bound` bayes's Wald-Lorden bound (an upper bound on its rate), `0+` TEST's samples with a positive "
              "LLR per hour; and the median / 95th-percentile delay over the runs.", "",
              "| noise mm / deg | model | kind | h, nats | FA/h | median ms | p95 ms |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for n, o in NOISES:
        for m in MODELS:
            for kind, h, fa, med, p95 in curve_points(units[(m, n)]):
                lines.append(f"| {n:g} / {o:g} | {m} | {kind} | {h:.3f} | {_rate(fa)} | {_ms(med, run_ms)} | "
                             f"{_ms(p95, run_ms)} |")
    lines += ["", "## Run time", "",
              f"Wall time of `run`: {man['wall_time_s']:.0f} s with {man['workers']} worker processes of "
              f"{man['threads_per_worker']} torch thread on a {man['cpus']}-CPU machine that other jobs shared (load "
              f"average {man['load_average_before'][0]:.1f} before, {man['load_average_after'][0]:.1f} after). CPU time: "
              f"{man['cpu_time_s']:.0f} s in all, about {man['cpu_time_s'] / man['workers']:.0f} s of wall time on "
              f"{man['workers']} cores of its own. Per (model, noise), one worker (FIT and TEST simulated and "
              "diagnosed, thresholds fitted, TEST counted, delay runs), wall / CPU seconds:",
              "", "| model | " + " | ".join(f"{n:g} mm" for n, _ in NOISES) + " |",
              "| --- | " + " | ".join("---" for _ in NOISES) + " |"]
    for m in MODELS:
        lines.append(f"| {m} | " + " | ".join(f"{_secs(man, 'unit_seconds', m, n)} / {_secs(man, 'unit_cpu_seconds', m, n)}"
                                               for n, _ in NOISES) + " |")
    return "\n".join(lines) + "\n"


def _secs(man: dict, which: str, m: str, n: float) -> str:
    v = man[which].get(f"{m}/{noise_key(n)}")
    return "-" if not isinstance(v, (int, float)) or isinstance(v, bool) else f"{v:.0f}"


def goals(runs: dict) -> list[str]:
    """The goals table: (model, measured, met) rows."""
    man, units = runs["manifest"], runs["units"]
    run_ms = man["run_s"] * 1000.0
    r_goal = man["rates"][GOAL_RATE]
    out = ["", "## (c) The issue's goals", "",
           f"At {HEADLINE_NOISE_MM:g} mm / 0.01 deg, for the shipped models; met: the measured value meets the goal.",
           "", "| goal | measured | met |", "| --- | --- | --- |"]

    def met(ok):
        return "met" if ok else "**not met**"

    for m in SHIPPED:
        u = units[(m, HEADLINE_NOISE_MM)]
        what = (f"| `{m}`: false alarms per hour at a chosen {_chosen(r_goal)}, on healthy motions never seen, within a "
                f"factor {GOAL_FACTOR:g} of it")
        mm = measured(u, "fit", GOAL_RATE)
        f = fit_of(u, GOAL_RATE)
        if mm is None or vacuous(f):
            k, hours, v, lo, hi = measured(u, "zero", "0+")
            out.append(f"{what} | no threshold can be chosen: {_degenerate_line(u)}; at h -> 0+ {_rate(v)} per hour ({k} "
                       f"in {hours:.2f} h; 95 % [{_rate(lo)}, {_rate(hi)}]) | **not met** |")
            continue
        k, hours, v, lo, hi = mm
        out.append(f"{what} | {_rate(v)} per hour ({k} in {hours:.2f} h; 95 % [{_rate(lo)}, {_rate(hi)}]) | "
                   f"{met(r_goal / GOAL_FACTOR <= v <= r_goal * GOAL_FACTOR)} |")
    ub = units[("bayes", HEADLINE_NOISE_MM)]
    method, h = reference(ub, GOAL_DELAY_RATE)
    b = pooled(ub, HEADLINE_SIZE_DEG, method, GOAL_DELAY_RATE) if method else None
    for m in SHIPPED:
        u = units[(m, HEADLINE_NOISE_MM)]
        p = pooled(u, HEADLINE_SIZE_DEG, "fit", GOAL_DELAY_RATE)
        what = (f"| `{m}`: median delay at {_chosen(man['rates'][GOAL_DELAY_RATE])}, {HEADLINE_SIZE_DEG:g} deg onsets, "
                f"<= {GOAL_DELAY_RATIO:g} x `bayes`-CUSUM's on the same runs")
        if b is None:
            out.append(f"{what} | `bayes` has no threshold | **not met** |")
            continue
        bname = f"`bayes` ({'fitted' if method == 'fit' else 'Wald-Lorden bound'}, h = {h:.3g})"
        if p is None:
            z = pooled(u, HEADLINE_SIZE_DEG, "zero", "0+")
            out.append(f"{what} | no threshold for the rate (table a); even at h -> 0+ {_ms(z[0], run_ms)} ms vs "
                       f"{bname} {_ms(b[0], run_ms)} ms: {z[0] / b[0]:.2f} x | **not met** |")
            continue
        rm, rb = measured(u, "fit", GOAL_DELAY_RATE), measured(ub, method, GOAL_DELAY_RATE)
        out.append(f"{what} | {_ms(p[0], run_ms)} ms vs {bname} {_ms(b[0], run_ms)} ms: {p[0] / b[0]:.2f} x (the "
                   f"thresholds' false alarms on TEST: {_rate(rm[2])} and {_rate(rb[2])} per hour) | "
                   f"{met(p[0] <= GOAL_DELAY_RATIO * b[0])} |")
    return out


def reading(runs: dict) -> list[str]:
    """What the tables show, every number from the runs."""
    man, units = runs["manifest"], runs["units"]
    run_ms = man["run_s"] * 1000.0
    out = ["## Reading the tables", ""]
    fitted = [(m, n) for m in MODELS for n, _ in NOISES if status(units[(m, n)]) in ("fitted", "partly")]
    kinds: dict = {}
    for m in MODELS:
        for n, _ in NOISES:
            st = status(units[(m, n)])
            if st not in ("fitted", "partly"):
                kinds.setdefault(st, []).append(f"`{m}` at {n:g} mm")
    words = {"never": "its healthy evidence is never positive", "rare": "too few healthy excursions to fit",
             "drift": "its healthy evidence drifts up"}
    para = (f"Thresholds could be fitted for {len(fitted)} of the {len(MODELS) * len(NOISES)} model x noise rows. "
            + "".join(f"Not for {', '.join(v)}: {words[k]}. " for k, v in kinds.items()))
    parts = []
    for m in MODELS:
        mm = measured(units[(m, HEADLINE_NOISE_MM)], "fit", GOAL_RATE)
        if mm is not None:
            zero = " (in effect h -> 0+)" if vacuous(fit_of(units[(m, HEADLINE_NOISE_MM)], GOAL_RATE)) else ""
            parts.append(f"`{m}` {_rate(mm[2])} [{_rate(mm[3])}, {_rate(mm[4])}]{zero}")
    if parts:
        para += (f"At a chosen 1 per hour and {HEADLINE_NOISE_MM:g} mm, TEST measures " + ", ".join(parts)
                 + " false alarms per hour. ")
    off, inside, vac, order = [], 0, [], []
    for m in MODELS:
        for n, _ in NOISES:
            u = units[(m, n)]
            hs = []
            for key, r in man["rates"].items():
                mm, f = measured(u, "fit", key), fit_of(u, key)
                if mm is None:
                    continue
                if vacuous(f):
                    vac.append(f"`{m}` at {n:g} mm ({_chosen(r)})")
                    continue
                hs.append((r, f))
                if mm[3] <= r <= mm[4]:
                    inside += 1
                else:
                    off.append(f"`{m}` at {n:g} mm, {_chosen(r)} ({mm[0]} alarms in {mm[1]:.1f} h: "
                               f"{mm[2] / r:.3g} x)")
            for (r1, f1), (r2, f2) in zip(hs, hs[1:]):
                if f2.h < f1.h:
                    order.append(f"`{m}` at {n:g} mm: h = {f2.h:.3g} for {_chosen(r2)} "
                                 f"({'extrapolated' if f2.extrapolated else 'measured'}) is below h = {f1.h:.3g} for "
                                 f"{_chosen(r1)} ({'extrapolated' if f1.extrapolated else 'measured'})")
    para += (f"The chosen rate lies inside TEST's 95 % interval for {inside} of the "
             f"{inside + len(off)} fitted thresholds" + (f"; outside it for {', '.join(off)}. " if off else ". "))
    if vac:
        para += (f"The fits for {', '.join(vac)} are in effect h -> 0+: every threshold gives fewer alarms than the "
                 "rate allows (table a); they are not counted above. ")
    if order:
        para += ("An extrapolated threshold for a lower rate can fall below the threshold for a higher one: "
                 + "; ".join(order) + ". ")
    heavy = []
    for m in MODELS:
        for n, _ in NOISES:
            f = next((f for f in (fit_of(units[(m, n)], k) for k in man["rates"]) if f is not None and f.extrapolated),
                     None)
            c = tail_check(f) if f is not None else None
            if c is not None and c[1] > 10 * c[2]:
                heavy.append(f"`{m}` at {n:g} mm: at h = {c[0]:.3g} FIT measured {c[1]:.3g} per hour, its tail "
                             f"{c[2]:.2g} (the tail from {f.tail_start:.3g}, "
                             f"{_n(units[(m, n)]['fit']['evidence']['excursions'], 'excursion')})")
    if heavy:
        para += ("Where the extrapolation misses, FIT's own measured curve already shows a tail far heavier than the "
                 "one exponential fitted to it (from the 400th highest excursion peak on, or the lowest with fewer "
                 "excursions): " + "; ".join(heavy) + ". ")
    ds = []
    for m in MODELS:
        u = units[(m, HEADLINE_NOISE_MM)]
        method, _ = reference(u, GOAL_DELAY_RATE) if m == "bayes" else ("fit", None)
        p = pooled(u, HEADLINE_SIZE_DEG, method, GOAL_DELAY_RATE) if method else None
        if p is not None:
            ds.append(f"`{m}`{' (bound)' if method == 'bound' else ''} {_ms(p[0], run_ms)} ms "
                      f"(p95 {_ms(p[1], run_ms)})")
    if ds:
        para += (f"At 1 per 8 h the median delay after a {HEADLINE_SIZE_DEG:g} deg onset at {HEADLINE_NOISE_MM:g} mm is "
                 + ", ".join(ds) + ".")
    out.append(para.strip())
    return out


# ============================================================================================
# the figure
# ============================================================================================
def figure(runs_dir: Path = DEFAULT_RUNS, out: Path = DEFAULT_FIGURE) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    runs = read_runs(runs_dir)
    man, units = runs["manifest"], runs["units"]
    colours = {"workspace": "tab:blue", "workspace_seq": "tab:orange", "ls": "tab:green", "bayes": "tab:red"}
    run_ms = man["run_s"] * 1000.0
    fig, axes = plt.subplots(1, len(NOISES), figsize=(15.0, 5.2), sharey=True)
    floor = 0.5  # ms: delays drawn at least here on the log axis
    for ax, (noise, orient) in zip(axes, NOISES):
        for m in MODELS:
            u = units[(m, noise)]
            pts = curve_points(u)
            c = colours[m]
            for kinds, style in ((("TEST", "TEST, few", "extrap."), "-"), (("bound",), ":")):
                sel = sorted((p for p in pts if p[0] in kinds and math.isfinite(p[3]) and p[2] > 0),
                             key=lambda p: -p[2])
                if not sel:
                    continue
                label = m if "TEST" in kinds else f"{m}, Wald-Lorden bound on the rate"
                meas = [p for p in sel if p[0] != "extrap."]
                ext = [p for p in sel if p[0] == "extrap."]
                if meas:
                    ax.plot([p[2] for p in meas], [max(p[3], floor) for p in meas], style, color=c, label=label)
                    many = [p for p in meas if p[0] != "TEST, few"]
                    ax.plot([p[2] for p in many], [max(p[3], floor) for p in many], "o", ms=3, color=c)
                    few = [p for p in meas if p[0] == "TEST, few"]
                    ax.plot([p[2] for p in few], [max(p[3], floor) for p in few], "D", ms=3, mfc="none", color=c)
                if ext:
                    link = meas[-1:] + ext
                    ax.plot([p[2] for p in link], [max(p[3], floor) for p in link], "--", color=c,
                            label=None if meas else label)
                    ax.plot([p[2] for p in ext], [max(p[3], floor) for p in ext], "o", ms=3, mfc="none", color=c)
            z = next(p for p in pts if p[0] == "0+")
            if math.isfinite(z[3]):
                k = u["test"]["thresholds"]["zero"]["0+"]["alarms"]
                x = z[2] if k else poisson_interval(0)[1] / u["test"]["hours"]
                ax.plot([x], [max(z[3], floor)], "s" if k else "<", ms=7, mfc="none", color=c,
                        label=f"{m}, h -> 0+" + ("" if k else " (no alarm: at the 95 % bound)"))
            for key in man["rates"]:  # the fitted chosen rates, where TEST (or FIT's tail) puts them
                at = u["test"]["thresholds"]["fit"].get(key)
                hit = [p for p in pts if at is not None and p[0] in ("TEST", "TEST, few", "extrap.") and p[1] == at["h"]]
                if hit and math.isfinite(hit[0][3]) and hit[0][2] > 0:
                    ax.plot([hit[0][2]], [max(hit[0][3], floor)], "*", ms=10, color=c)
        for key, r in man["rates"].items():
            ax.axvline(r, color="0.8", lw=0.8, zorder=0)
            ax.text(r, 1.01, key, transform=ax.get_xaxis_transform(), ha="center", fontsize=8, color="0.4")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_xlabel("false alarms per hour of healthy motion")
        ax.set_title(f"{noise:g} mm / {orient:g} deg" + (" (the issue's)" if noise == HEADLINE_NOISE_MM else ""),
                     fontsize=10, pad=14)
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        ax.legend(fontsize=6.5, loc="best")
    axes[0].set_ylabel(f"median detection delay after a {HEADLINE_SIZE_DEG:g} deg onset, ms")
    fig.suptitle("CUSUM operating characteristic, per model: the median delay at a threshold against its false alarms "
                 f"per hour ({run_ms / 1000:g} s runs)\nsolid: measured on TEST (open diamonds: fewer than 10 alarms); "
                 "dashed: no alarm on TEST, FIT's tail extrapolated; stars: the thresholds fitted for the chosen rates "
                 "(grey lines), at the rate TEST gave them", fontsize=10)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, metadata={"Software": None})
    plt.close(fig)


def report(runs: Path = DEFAULT_RUNS, out: Path = DEFAULT_REPORT, fig: Path = DEFAULT_FIGURE) -> str:
    text = make_report(runs)
    figure(runs, fig)
    Path(out).write_bytes(text.encode("utf-8"))
    return text


# ============================================================================================
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="alarms.py", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name in ("run", "report", "all"):
        p = sub.add_parser(name)
        if name in ("run", "all"):
            p.add_argument("--out" if name == "run" else "--runs", type=Path, default=DEFAULT_RUNS, dest="runs")
            p.add_argument("--workers", type=int, default=2)
            p.add_argument("--fit-hours", type=float, default=FIT_HOURS)
            p.add_argument("--test-hours", type=float, default=TEST_HOURS)
            p.add_argument("--seq-fit-hours", type=float, default=SEQ_FIT_HOURS)
            p.add_argument("--seq-test-hours", type=float, default=SEQ_TEST_HOURS)
            p.add_argument("--runs-per-cell", type=int, default=RUNS_PER_CELL)
        if name in ("report", "all"):
            if name == "report":
                p.add_argument("--runs", type=Path, default=DEFAULT_RUNS)
            p.add_argument("--out" if name == "report" else "--report", type=Path, default=DEFAULT_REPORT,
                           dest="report")
            p.add_argument("--figure", type=Path, default=DEFAULT_FIGURE)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.what in ("run", "all"):
        settings = {"fit_hours": args.fit_hours, "test_hours": args.test_hours,
                    "seq_fit_hours": args.seq_fit_hours, "seq_test_hours": args.seq_test_hours,
                    "runs_per_cell": args.runs_per_cell}
        if min(settings.values()) <= 0 or args.workers < 1:
            ap.error("hours, --runs-per-cell and --workers must be > 0")
        run(args.runs, settings, args.workers, argv)
    if args.what in ("report", "all"):
        try:
            report(args.runs, args.report, args.figure)
        except RunFileError as exc:
            print(f"alarms.py report: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {_rel(args.report)} and {_rel(args.figure)}")
    print(f"alarms.py {args.what}: {time.perf_counter() - t0:.1f} s wall time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
