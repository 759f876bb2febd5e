#!/usr/bin/env python
"""Issue 24, part 6: diagnosing simulated real arms before and after commissioning
(``experiments/commissioning.md``, generated from the runs saved in ``experiments/runs_commissioning``).

    PY=.venv/bin/python
    $PY experiments/commissioning.py run [--arms 4] [--out experiments/runs_commissioning]
    $PY experiments/commissioning.py report [--runs experiments/runs_commissioning] [--out experiments/commissioning.md]
    $PY experiments/commissioning.py all [--arms 4]         # run, then report

``run``: per simulated real UR10 (``draw_true_arm("ur10", seed=k)``, k = 0 .. arms-1), with its own
tracker placement, marker and clock offset, commissions a healthy random motion per condition (run
length 10, 30, 60, 120 s at the tracker's 0.05 mm; tracker noise 0.02, 0.05, 0.2 mm at 60 s) and
saves each ``commissioning.yaml`` with a ``commissioning.json`` of its facts (or the refusal's line);
then simulates held-out test motions through the same tracker (healthy, every joint at 0.5 and at
0.1 deg) and scores ``workspace``, ``ls`` and ``bayes`` per sample knowing the arm four ways
(``nominal``, ``calibration``, ``commissioned_L<length>``, and the ``reference``: the exact nominal
arm), one JSON of counts per (arm, noise, knowing, diagnoser). The simulated files live in a
temporary folder and are not kept.

``report``: reads only the saved files (``manifest.json``, ``arm<k>/arm.json``,
``arm<k>/commissioning/<condition>/commissioning.json``, ``arm<k>/scores/n<noise>/<knowing>/*.json``)
and writes the tables; a missing or malformed file is one line naming it (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
DEFAULT_RUNS = HERE / "runs_commissioning"
DEFAULT_REPORT = HERE / "commissioning.md"
MADE_BY = "experiments/commissioning.py"

MODEL = "ur10"
LENGTHS_S = (10.0, 30.0, 60.0, 120.0)  # the run-length sweep, at BASE_NOISE_MM
NOISES_MM = (0.02, 0.05, 0.2)  # the tracker-noise sweep, at BASE_LENGTH_S
BASE_NOISE_MM, BASE_LENGTH_S = 0.05, 60.0
ORIENTATION_DEG_PER_MM = 0.2  # the tracker's orientation noise: a fifth of its position noise, mm -> deg
SIZES_DEG = (0.5, 0.1)  # the fault sizes of the test runs
HEALTHY_BASELINE_DEG = 0.1  # ls and bayes score the healthy runs with the baseline told this fault size
DIAGNOSERS = ("workspace", "ls", "bayes")
TEST_MOTIONS, TEST_DURATION_S, TEST_SEED = 3, 12.0, 100  # heldout_random's seed family, test_seed = TEST_SEED + arm
JOINTS_HZ, TRACKER_HZ, SERVO_LAG_S, T0_S = 125.0, 120.0, 0.004, 1000.0
CENTRE_DEG, SPAN_DEG = (0.0, -90.0, 90.0, -90.0, 90.0, 0.0), 170.0  # the commissioning motion's joint ranges
COMMISSION_MOTION_SEED = 1000  # + arm
KNOWINGS = ("nominal", "calibration", "commissioned", "reference")
#: goals of issue 24 (part 6)
GOAL_HEALTHY, GOAL_05, GOAL_01_POINTS, GOAL_CLOCK_MS, GOAL_RESIDUAL = 99.5, 99.0, 2.0, 1.0, 1.5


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


def orientation_deg(noise_mm: float) -> float:
    return round(noise_mm * ORIENTATION_DEG_PER_MM, 6)


def condition_name(length_s: float, noise_mm: float) -> str:
    return f"L{length_s:g}_n{noise_mm:g}"


def conditions() -> list[tuple[float, float]]:
    """(length s, noise mm) of every commissioning run of an arm: the length sweep, then the noise sweep."""
    out = [(L, BASE_NOISE_MM) for L in LENGTHS_S]
    return out + [(BASE_LENGTH_S, s) for s in NOISES_MM if (BASE_LENGTH_S, s) not in out]


def noise_dir(noise_mm: float) -> str:
    return f"n{noise_mm:g}"


# ============================================================================================
# run
# ============================================================================================
def arm_setup(k: int) -> dict:
    """Arm k's tracker (1.5 .. 2.5 m from the base), marker (4 .. 8 cm off the flange) and clock offset
    (10 .. 90 ms), drawn deterministically from k."""
    import numpy as np

    rng = np.random.default_rng([24, 6, k])
    dist, height = 1.5 + rng.uniform(), rng.uniform(0.2, 0.8)
    az = rng.uniform(-math.pi, math.pi)
    horiz = math.sqrt(dist ** 2 - height ** 2)

    def rotvec(max_angle):
        axis = rng.normal(size=3)
        return axis / np.linalg.norm(axis) * rng.uniform(0.2, max_angle)

    tracker = [horiz * math.cos(az), horiz * math.sin(az), height, *rotvec(math.pi)]
    d = rng.normal(size=3)
    marker = [*(d / np.linalg.norm(d) * rng.uniform(0.04, 0.08)), *rotvec(1.0)]
    offset = 0.010 + 0.080 * rng.uniform()
    return {"arm": k, "true_arm": f"draw_true_arm({MODEL!r}, seed={k})",
            "tracker_in_base": [round(float(x), 5) for x in tracker],
            "marker_in_tool0": [round(float(x), 5) for x in marker],
            "time_offset_s": round(float(offset), 5)}


def _tool_deviation_mm(true, nominal) -> float:
    """Median distance between the true and the nominal arm's tool0 over 400 random configurations."""
    import torch

    g = torch.Generator().manual_seed(0)
    q = (torch.rand(400, 6, generator=g, dtype=torch.float64) * 2 - 1) * math.pi
    d = torch.linalg.vector_norm(true.fk(q)[:, :3, 3] - nominal.fk(q)[:, :3, 3], dim=-1)
    return float(d.median()) * 1e3


def _spec(setup: dict, noise_mm: float, seed: int):
    from ur10fd.io.tracker import TrackerSpec

    return TrackerSpec(tracker_in_base=tuple(setup["tracker_in_base"]), marker_in_tool0=tuple(setup["marker_in_tool0"]),
                       rate_hz=TRACKER_HZ, time_offset_s=setup["time_offset_s"], position_noise_mm=noise_mm,
                       orientation_noise_deg=orientation_deg(noise_mm), seed=seed)


def _reading_keys(sim) -> dict:
    """The recording keys that read a simulation's files back, without those a commissioning estimates."""
    return {k: v for k, v in sim.recording().items() if k not in ("base_offset", "tcp_offset", "time_offset_s")}


def _write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")


def commission_arm(k: int, setup: dict, true, tmp: Path, out: Path) -> dict:
    """Every commissioning condition of arm k: {condition: commissioning.yaml path or None (refused)}."""
    import dataclasses

    from ur10fd.io.commissioning import commission
    from ur10fd.io.tracker import simulate_streams
    from ur10fd.sim.faults import FaultSpec
    from ur10fd.sim.plant import Plant
    from ur10fd.sim.trajectory import make_trajectory

    paths = {}
    for ci, (L, noise) in enumerate(conditions()):
        name = condition_name(L, noise)
        d = tmp / "commissioning" / name
        traj = make_trajectory("random", duration_s=L, seed=COMMISSION_MOTION_SEED + k, robot=true,
                               lower_deg=[c - SPAN_DEG for c in CENTRE_DEG], upper_deg=[c + SPAN_DEG for c in CENTRE_DEG])
        sim = simulate_streams(d / "joints.csv", d / "tracker.csv", Plant(true, FaultSpec(offset_deg=0.0)), traj,
                               JOINTS_HZ, 0, _spec(setup, noise, 10_000 + 100 * k + ci), servo_lag_s=SERVO_LAG_S,
                               t0_s=T0_S)
        facts = {"arm": k, "condition": name, "duration_s": L, "position_noise_mm": noise,
                 "orientation_noise_deg": orientation_deg(noise), "time_offset_true_s": setup["time_offset_s"],
                 "motion": f"random, seed {COMMISSION_MOTION_SEED + k}, joints {SPAN_DEG:g} deg around {list(CENTRE_DEG)}"}
        folder = out / f"arm{k}" / "commissioning" / name
        folder.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        try:
            run = commission(sim.joints_path, sim.tracker_path, MODEL, recording=_reading_keys(sim))
        except ValueError as exc:
            facts.update(refused=str(exc).replace(f"{d}/", ""), seconds=time.perf_counter() - t0)
            _write_json(folder / "commissioning.json", facts)
            paths[name] = None
            print(f"arm {k} {name}: refused: {facts['refused']}", flush=True)
            continue
        seconds = time.perf_counter() - t0
        run = dataclasses.replace(run, joints_path="joints.csv", tracker_path="tracker.csv")  # simulated, not kept
        run.write(d / "written")
        shutil.copyfile(d / "written" / "commissioning.yaml", folder / "commissioning.yaml")  # no .md, no .png
        r = run.result
        facts.update(refused=None, samples=int(r.run["samples"]), fitted=int(r.run["fitted"]),
                     held_out=int(r.run["held_out"]), fitted_span_s=float(r.run["fitted_span_s"]),
                     residuals={"before": r.residuals["before"], "after": r.residuals["after"]},
                     noise_estimated={"position_mm": float(r.noise["position_mm"]),
                                      "orientation_deg": float(r.noise["orientation_deg"])},
                     time_offset_s=float(r.time_offset_s), time_offset_stderr_ms=float(r.stderr["time_offset_ms"]),
                     condition_number=float(r.observability["condition_number"]), seconds=seconds)
        _write_json(folder / "commissioning.json", facts)
        paths[name] = folder / "commissioning.yaml"
        print(f"arm {k} {name}: {run.closing_line()} ({seconds:.1f} s)", flush=True)
    return paths


def _runs():
    """The test runs of one motion: (index, faulty joint (0: healthy), size deg)."""
    runs = [(0, 0.0)] + [(j, s) for s in SIZES_DEG for j in range(1, 7)]
    return [(r, j, s) for r, (j, s) in enumerate(runs)]


def _pooled(recs, labels):
    import torch

    q = torch.cat([r.q_cmd_rad for r in recs])
    pose = torch.cat([r.pose for r in recs])
    t = torch.cat([r.t_s for r in recs])
    y = torch.cat([torch.full((len(r),), j, dtype=torch.int64) for r, (j, _) in zip(recs, labels)])
    size = torch.cat([torch.full((len(r),), s, dtype=torch.float64) for r, (_, s) in zip(recs, labels)])
    return {"q": q, "pose": pose, "t": t, "y": y, "size": size}


def _counts(pred, y, size) -> dict:
    import torch

    h = size == 0
    out = {"healthy": {"n": int(h.sum()), "false_alarms": int((pred[h] != 0).sum()),
                       "predicted": torch.bincount(pred[h], minlength=7).tolist()}, "faults": {}}
    for s in SIZES_DEG:
        m = size == s
        ym, pm = y[m], pred[m]
        out["faults"][f"{s:g}"] = {
            "n": int(m.sum()), "correct": int((pm == ym).sum()), "called_healthy": int((pm == 0).sum()),
            "per_joint": {"n": [int((ym == j).sum()) for j in range(1, 7)],
                          "correct": [int(((ym == j) & (pm == j)).sum()) for j in range(1, 7)]}}
    return out


def _argmax(diag, data, rows):
    from ur10fd.jobs.evaluation import class_log_posteriors

    lp, _ = class_log_posteriors(diag, data["q"][rows], data["pose"][rows], data["t"][rows])
    return lp.argmax(1)


def score(data: dict, robot, workspace, noise_mm: float) -> dict:
    """{diagnoser: (counts, sources)} of the three diagnosers knowing ``robot`` on ``data``."""
    import torch

    from ur10fd.learn.baselines import make_baseline

    out = {}
    every = torch.ones(len(data["y"]), dtype=torch.bool)
    out["workspace"] = (_counts(_argmax(workspace, data, every), data["y"], data["size"]), {"all": workspace.source})
    for name in ("ls", "bayes"):
        pred = torch.full((len(data["y"]),), -1, dtype=torch.int64)
        sources = {}
        for s in SIZES_DEG:
            rows = data["size"] == s
            if s == HEALTHY_BASELINE_DEG:
                rows = rows | (data["size"] == 0)
            b = make_baseline(name, robot, position_mm=noise_mm, orientation_deg=orientation_deg(noise_mm), fault_deg=s,
                              window=1)
            pred[rows] = _argmax(b, data, rows)
            sources[f"{s:g}"] = b.source
        assert bool((pred >= 0).all())
        out[name] = (_counts(pred, data["y"], data["size"]), sources)
    return out


def residual(data: dict, robot, marker) -> dict:
    """RMS over the healthy samples of the distance (mm) and the angle (deg) between the marker's pose
    as measured (mapped by the knowing's registration) and as the knowing's arm predicts it."""
    import torch

    h = data["size"] == 0
    M = torch.as_tensor(marker, dtype=torch.float64)
    meas, pred = data["pose"][h] @ M, robot.fk(data["q"][h]) @ M
    dp = torch.linalg.vector_norm(meas[:, :3, 3] - pred[:, :3, 3], dim=-1) * 1e3
    R = meas[:, :3, :3].transpose(1, 2) @ pred[:, :3, :3]
    ang = torch.rad2deg(torch.arccos(((R.diagonal(dim1=1, dim2=2).sum(-1) - 1) / 2).clamp(-1, 1)))
    return {"samples": int(h.sum()), "position_mm": float(dp.square().mean().sqrt()),
            "orientation_deg": float(ang.square().mean().sqrt())}


def score_arm(k: int, setup: dict, true, commissioned: dict, tmp: Path, out: Path) -> None:
    """Arm k's test runs at every noise level, scored knowing the arm every way."""
    from ur10fd.io.checkpoint import load_diagnoser
    from ur10fd.io.commissioning import load_commissioning
    from ur10fd.io.robot_log import read_log
    from ur10fd.io.tracker import simulate_streams
    from ur10fd.sim.faults import FaultSpec
    from ur10fd.sim.motions import Random
    from ur10fd.sim.robot import load_robot
    from ur10fd.sim.rotations import pose_vector_to_matrix
    from ur10fd.sim.testsets import HELDOUT_SEED_BASE
    from ur10fd.sim.plant import Plant
    import torch

    nominal = load_robot(MODEL)
    base = load_diagnoser("workspace")
    true_marker = pose_vector_to_matrix(torch.tensor(setup["marker_in_tool0"], dtype=torch.float64))
    motions = [Random(seed=HELDOUT_SEED_BASE + (TEST_SEED + k) * 100_000 + i, duration_s=TEST_DURATION_S, robot=true)
               for i in range(TEST_MOTIONS)]
    for ni, noise in enumerate(NOISES_MM):
        t_start = time.perf_counter()
        sims = {"true": [], "reference": []}
        labels = []
        for i, motion in enumerate(motions):
            sign = 1.0 if i % 2 == 0 else -1.0
            for r, joint, size in _runs():
                seed = 2_000_000 + 2 * (((k * len(NOISES_MM) + ni) * TEST_MOTIONS + i) * len(_runs()) + r)
                for which, arm in (("true", true), ("reference", nominal)):
                    d = tmp / "test" / noise_dir(noise) / which / f"m{i}_r{r}"
                    sims[which].append(simulate_streams(
                        d / "joints.csv", d / "tracker.csv", Plant(arm, FaultSpec(offset_deg=sign * size)), motion,
                        JOINTS_HZ, joint, _spec(setup, noise, seed), servo_lag_s=SERVO_LAG_S, t0_s=T0_S))
                labels.append((joint, size))
        # what each knowing reads: the tracker's true registration, marker and clock, or the commissioning's
        readings = {"true": _pooled([read_log(s.joints_path, s.recording(), robot=nominal) for s in sims["true"]],
                                    labels),
                    "reference": _pooled([read_log(s.joints_path, s.recording(), robot=nominal)
                                          for s in sims["reference"]], labels)}
        knowings = [("nominal", readings["true"], nominal, base, true_marker, "the nominal ur10; the tracker's true "
                     "registration, marker and clock"),
                    ("calibration", readings["true"], true, None, true_marker, "the arm's own calibration file (the true "
                     "arm); the tracker's true registration, marker and clock"),
                    ("reference", readings["reference"], nominal, base, true_marker, "the exact nominal arm simulated "
                     "through the same tracker; the nominal ur10 and the true registration, marker and clock")]
        for L in LENGTHS_S if noise == BASE_NOISE_MM else (BASE_LENGTH_S,):
            path = commissioned[condition_name(L, noise)]
            if path is None:
                continue
            cf = load_commissioning(path)
            keys = cf.recording()
            data = _pooled([read_log(s.joints_path, {**_reading_keys(s), **keys}, robot=cf.commissioned_robot())
                            for s in sims["true"]], labels)
            knowings.append((f"commissioned_L{L:g}", data, cf.commissioned_robot(),
                             load_diagnoser("workspace", commissioning=path), cf.marker,
                             f"commissioned from the {L:g} s run at {noise:g} mm "
                             f"({_rel(path)}): its arm, registration, marker and clock"))
        for knowing, data, robot, ws, marker, what in knowings:
            if ws is None:  # the arm's calibration: the shipped model serving the true arm
                ws = load_diagnoser("workspace")
                ws.robot = load_robot(MODEL, calibration=true.calibration)
            folder = out / f"arm{k}" / "scores" / noise_dir(noise) / knowing
            for name, (counts, sources) in score(data, robot, ws, noise).items():
                _write_json(folder / f"{name}.json", {
                    "arm": k, "noise_mm": noise, "orientation_noise_deg": orientation_deg(noise), "knowing": knowing,
                    "what": what, "diagnoser": name, "sources": sources, "kinematics_hash": robot.kinematics_hash,
                    "healthy_scored_with": ("the model" if name == "workspace" else
                                            f"the fault_deg={HEALTHY_BASELINE_DEG:g} baseline"),
                    **counts})
            _write_json(folder / "residual.json", {"arm": k, "noise_mm": noise, "knowing": knowing,
                                                   **residual(data, robot, marker)})
        print(f"arm {k} noise {noise:g} mm: {len(knowings)} ways of knowing the arm scored "
              f"({time.perf_counter() - t_start:.1f} s)", flush=True)


def run(arms: int = 4, out: Path = DEFAULT_RUNS, argv=None) -> float:
    import torch

    from ur10fd.sim.calibration import draw_true_arm
    from ur10fd.sim.robot import load_robot

    torch.set_flush_denormal(True)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        manifest = out / "manifest.json"
        try:
            ours = json.loads(manifest.read_text()).get("made_by") == MADE_BY
        except (OSError, ValueError, AttributeError):
            ours = False
        if not ours:
            raise SystemExit(f"commissioning.py run: {out} is not empty and holds no manifest.json of {MADE_BY}: "
                             "give another --out")
        shutil.rmtree(out)  # a previous run of this script: replaced whole
    out.mkdir(parents=True)
    nominal = load_robot(MODEL)
    with tempfile.TemporaryDirectory(prefix="ur10fd-commissioning-") as td:
        for k in range(arms):
            tmp = Path(td) / f"arm{k}"
            setup = arm_setup(k)
            cal = draw_true_arm(MODEL, seed=k)
            true = load_robot(MODEL, calibration=cal)
            setup.update(kinematics_hash=true.kinematics_hash, tool_deviation_mm=_tool_deviation_mm(true, nominal))
            _write_json(out / f"arm{k}" / "arm.json", setup)
            commissioned = commission_arm(k, setup, true, tmp, out)
            score_arm(k, setup, true, commissioned, tmp, out)
            shutil.rmtree(tmp)
    wall = time.perf_counter() - t0
    import platform

    from ur10fd.io.checkpoint import load_diagnoser

    trained = load_diagnoser("workspace").config["measurement"]

    _write_json(out / "manifest.json", {
        "made_by": MADE_BY,
        "command": "python experiments/commissioning.py " + " ".join(argv or ["run", "--arms", str(arms)]),
        "arms": arms, "model": MODEL, "lengths_s": list(LENGTHS_S), "noises_mm": list(NOISES_MM),
        "orientation_noise_deg": {f"{s:g}": orientation_deg(s) for s in NOISES_MM},
        "base_noise_mm": BASE_NOISE_MM, "base_length_s": BASE_LENGTH_S,
        "conditions": [condition_name(L, s) for L, s in conditions()],
        "sizes_deg": list(SIZES_DEG), "healthy_baseline_deg": HEALTHY_BASELINE_DEG, "diagnosers": list(DIAGNOSERS),
        "test_motions": TEST_MOTIONS, "test_duration_s": TEST_DURATION_S, "test_seed": TEST_SEED,
        "joints_hz": JOINTS_HZ, "tracker_hz": TRACKER_HZ, "servo_lag_s": SERVO_LAG_S, "t0_s": T0_S,
        "centre_deg": list(CENTRE_DEG), "span_deg": SPAN_DEG, "commission_motion_seed": COMMISSION_MOTION_SEED,
        "workspace_training_noise": {"position_mm": list(trained["position_mm"]),
                                     "orientation_deg": list(trained["orientation_deg"])},
        "wall_time_s": wall, "threads": 1, "torch": torch.__version__, "python": platform.python_version()})
    return wall


# ============================================================================================
# report
# ============================================================================================
def _load(path: Path) -> dict:
    if not path.is_file():
        raise RunFileError(path, "missing (run python experiments/commissioning.py run)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RunFileError(path, f"not valid JSON ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, dict):
        raise RunFileError(path, f"not a JSON object (a {type(data).__name__})")
    return data


def _get(data: dict, path: Path, *keys, kind=(int, float)):
    x = data
    for k in keys:
        if not isinstance(x, dict) or k not in x:
            raise RunFileError(path, f"has no {'.'.join(keys)}")
        x = x[k]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if isinstance(x, bool) and bool not in kinds or not isinstance(x, kinds):
        raise RunFileError(path, f"{'.'.join(keys)} is {x!r}, not a {' or '.join(k.__name__ for k in kinds)}")
    if isinstance(x, float) and not math.isfinite(x):
        raise RunFileError(path, f"{'.'.join(keys)} is {x!r}, not finite")
    return x


def _count(data: dict, path: Path, *keys) -> int:
    v = _get(data, path, *keys, kind=int)
    if v < 0:
        raise RunFileError(path, f"{'.'.join(keys)} is {v}, a count below 0")
    return v


def read_counts(path: Path) -> dict:
    """A diagnoser's counts file: {"healthy": (n, false_alarms), "0.5": (n, correct), "0.1": (n, correct)}."""
    d = _load(path)
    n, fa = _count(d, path, "healthy", "n"), _count(d, path, "healthy", "false_alarms")
    out = {"healthy": (n, fa)}
    for s in SIZES_DEG:
        key = f"{s:g}"
        out[key] = (_count(d, path, "faults", key, "n"), _count(d, path, "faults", key, "correct"))
    for key, (a, b) in out.items():
        if b > a or a == 0:
            raise RunFileError(path, f"{key}: {b} of {a} samples is not a count of samples")
    return out


def read_runs(runs: Path) -> dict:
    """Every saved file the report needs, checked: {"manifest", "arms", "commissioning", "scores", "residual"}."""
    runs = Path(runs)
    man_path = runs / "manifest.json"
    man = _load(man_path)
    if man.get("made_by") != MADE_BY:
        raise RunFileError(man_path, f"made_by is {man.get('made_by')!r}, not {MADE_BY}")
    arms = _count(man, man_path, "arms")
    for key in ("lengths_s", "noises_mm", "conditions", "sizes_deg", "diagnosers"):
        _get(man, man_path, key, kind=list)
    if (man["lengths_s"] != list(LENGTHS_S) or man["noises_mm"] != list(NOISES_MM)
            or man["sizes_deg"] != list(SIZES_DEG) or man["diagnosers"] != list(DIAGNOSERS)
            or man["conditions"] != [condition_name(L, s) for L, s in conditions()]):
        raise RunFileError(man_path, "its lengths, noises, conditions, sizes or diagnosers are not this script's")
    if arms < 1:
        raise RunFileError(man_path, "arms must be at least 1")
    out = {"path": str(runs), "manifest": man, "arms": [], "commissioning": {}, "scores": {}, "residual": {}}
    for k in range(arms):
        p = runs / f"arm{k}" / "arm.json"
        a = _load(p)
        for key in ("time_offset_s", "tool_deviation_mm"):
            _get(a, p, key)
        for key in ("tracker_in_base", "marker_in_tool0"):
            v = _get(a, p, key, kind=list)
            if len(v) != 6 or not all(isinstance(x, (int, float)) for x in v):
                raise RunFileError(p, f"{key} must be 6 numbers")
        out["arms"].append(a)
        for L, s in conditions():
            name = condition_name(L, s)
            p = runs / f"arm{k}" / "commissioning" / name / "commissioning.json"
            c = _load(p)
            refused = c.get("refused", 0)
            if refused is not None and not isinstance(refused, str):
                raise RunFileError(p, "refused must be null or the refusal's line")
            if refused is None:
                for part in ("before", "after"):
                    for where in ("in_sample", "held_out"):
                        for unit in ("position_mm", "orientation_deg"):
                            _get(c, p, "residuals", part, where, unit)
                for key in ("time_offset_s", "time_offset_true_s", "samples", "seconds", "condition_number"):
                    _get(c, p, key)
                if not (p.parent / "commissioning.yaml").is_file():
                    raise RunFileError(p.parent / "commissioning.yaml", "missing (the commissioning it describes)")
            out["commissioning"][(k, name)] = c
        for s in NOISES_MM:
            for knowing in _knowings(out, k, s):
                folder = runs / f"arm{k}" / "scores" / noise_dir(s) / knowing
                for dn in DIAGNOSERS:
                    out["scores"][(k, s, knowing, dn)] = read_counts(folder / f"{dn}.json")
                p = folder / "residual.json"
                r = _load(p)
                out["residual"][(k, s, knowing)] = {u: _get(r, p, u) for u in ("position_mm", "orientation_deg")}
    return out


def _knowings(runs: dict, k: int, noise: float) -> list[str]:
    """The ways of knowing arm k scored at a noise level: nominal, calibration, reference, and each
    commissioning at that noise that was not refused."""
    out = ["nominal", "calibration", "reference"]
    for L, s in conditions():
        if s == noise and runs["commissioning"][(k, condition_name(L, s))].get("refused") is None:
            out.append(f"commissioned_L{L:g}")
    return out


def _pct(a: int, b: int) -> float:
    return 100.0 * a / b


def _fmt(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f}"


def pooled(runs: dict, noise: float, knowing: str, diag: str, key: str):
    """(pooled count, pooled n, per-arm percentages) over the arms that have this knowing; key
    ``healthy`` (false alarms) or a fault size (correct)."""
    hits = n = 0
    per = []
    for k in range(len(runs["arms"])):
        c = runs["scores"].get((k, noise, knowing, diag))
        if c is None:
            continue
        nn, h = c[key]
        hits, n = hits + h, n + nn
        per.append(_pct(h, nn))
    return hits, n, per


def _cell(runs, noise, knowing, diag, key) -> str:
    hits, n, per = pooled(runs, noise, knowing, diag, key)
    if not n:
        return "-"
    if len(per) == 1:
        return _fmt(_pct(hits, n))
    return f"{_fmt(_pct(hits, n))} ({_fmt(min(per))}-{_fmt(max(per))})"


def _range(xs, digits=3, fmt="g") -> str:
    if not xs:
        return "-"
    lo, hi = min(xs), max(xs)
    f = (lambda v: f"{v:.{digits}{fmt}}")
    return f(lo) if f(lo) == f(hi) else f"{f(lo)}-{f(hi)}"


def _commissioned(runs, name):
    """The arms' commissioning.json of a condition that were not refused, and the refused ones."""
    arms = range(len(runs["arms"]))
    done = [runs["commissioning"][(k, name)] for k in arms if runs["commissioning"][(k, name)].get("refused") is None]
    refused = [(k, runs["commissioning"][(k, name)]["refused"]) for k in arms
               if runs["commissioning"][(k, name)].get("refused") is not None]
    return done, refused


def _refusals(runs, conds) -> list[str]:
    """Lines of the refused commissionings of ``conds`` ((label, condition) pairs), arms with the same line together."""
    out = []
    for label, name in conds:
        by_text: dict = {}
        for k, why in _commissioned(runs, name)[1]:
            by_text.setdefault(why, []).append(k)
        out += [f"- {label}, arm{'s' if len(ks) > 1 else ''} {', '.join(map(str, ks))}: {why}"
                for why, ks in by_text.items()]
    return ["", "Refused (the refusal's line, as `commission` gives it):", "", *out] if out else []


def _ratio(c: dict, part="after", where="held_out", unit="position_mm") -> float:
    noise = c["position_noise_mm"] if unit == "position_mm" else c["orientation_noise_deg"]
    return c["residuals"][part][where][unit] / (math.sqrt(3) * noise)


def _clock_ms(c: dict) -> float:
    return abs(c["time_offset_s"] - c["time_offset_true_s"]) * 1e3


def _quality_rows(runs, rows) -> list[str]:
    """Table rows of commissioning quality for (label, length, noise) conditions."""
    out = []
    for label, L, s in rows:
        name = condition_name(L, s)
        done, refused = _commissioned(runs, name)
        knowing = f"commissioned_L{L:g}"
        if not done:
            out.append(f"| {label} | refused ({len(refused)} of {len(runs['arms'])} arms, below) | - | - | - | - | - | - "
                       f"| {_cell(runs, s, 'reference', 'workspace', 'healthy')} | - | "
                       f"{_cell(runs, s, 'reference', 'workspace', '0.1')} |")
            continue
        note = f" ({len(refused)} of {len(runs['arms'])} refused)" if refused else ""
        out.append(
            f"| {label}{note} | {_range([c['samples'] for c in done], 0, 'f')} "
            f"| {_range([_ratio(c) for c in done], 2, 'f')} "
            f"| {_range([_ratio(c, unit='orientation_deg') for c in done], 2, 'f')} "
            f"| {_range([_ratio(c, where='in_sample') for c in done], 2, 'f')} "
            f"| {_range([c['residuals']['before']['held_out']['position_mm'] for c in done], 2, 'f')} "
            f"| {max(_clock_ms(c) for c in done):.2g} "
            f"| {_cell(runs, s, knowing, 'workspace', 'healthy')} | {_cell(runs, s, 'reference', 'workspace', 'healthy')} "
            f"| {_cell(runs, s, knowing, 'workspace', '0.1')} | {_cell(runs, s, 'reference', 'workspace', '0.1')} |")
    return out


QUALITY_HEAD = ("| {what} | samples | held-out residual after / (sqrt(3) noise), position | the same, orientation "
                "| in-sample, position | residual before, held-out, mm | clock-offset error, ms (max) "
                "| workspace false alarms after, % | reference | workspace 0.1 deg after, % | reference |\n"
                "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")

COUNTS_HEAD = ("| noise mm | knowing | diagnoser | healthy n | false alarms | 0.5 deg n | correct | 0.1 deg n | correct |\n"
               "| --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def counts_rows(runs) -> list[tuple]:
    """(noise, knowing, diagnoser, healthy n, false alarms, 0.5 n, correct, 0.1 n, correct), pooled over the arms."""
    out = []
    knowings = []
    for s in NOISES_MM:
        seen = []
        for k in range(len(runs["arms"])):
            seen += [kn for kn in _knowings(runs, k, s) if kn not in seen]
        order = ["nominal", "calibration"] + sorted((kn for kn in seen if kn.startswith("commissioned_")),
                                                    key=lambda kn: float(kn.split("_L")[1])) + ["reference"]
        knowings += [(s, kn) for kn in order if kn in seen]
    for s, kn in knowings:
        for dn in DIAGNOSERS:
            row = [s, kn, dn]
            for key in ("healthy", *(f"{x:g}" for x in SIZES_DEG)):
                hits, n, _ = pooled(runs, s, kn, dn, key)
                row += [n, hits]
            out.append(tuple(row))
    return out


def reading(runs: dict) -> list[str]:
    """The report's summary: what the tables show, every number computed from the runs."""
    man = runs["manifest"]
    base_kn = f"commissioned_L{man['base_length_s']:g}"
    gaps, nominal_fa = [], []
    for s in man["noises_mm"]:
        for dn in DIAGNOSERS:
            for key in ("healthy", *(f"{x:g}" for x in SIZES_DEG)):
                a, n, _ = pooled(runs, s, base_kn, dn, key)
                b, nr, _ = pooled(runs, s, "reference", dn, key)
                if n and nr:
                    gaps.append(abs(_pct(a, n) - _pct(b, nr)))
            f, n, _ = pooled(runs, s, "nominal", dn, "healthy")
            nominal_fa.append(_pct(f, n))
    tr = man.get("workspace_training_noise")
    if not isinstance(tr, dict) or not all(isinstance(tr.get(k), list) and len(tr[k]) == 2
                                           for k in ("position_mm", "orientation_deg")):
        raise RunFileError(Path(runs["path"]) / "manifest.json", "workspace_training_noise must give the position_mm "
                                                                "and orientation_deg ranges the model was trained on")
    top = max(man["noises_mm"])
    ref_fa = [_pct(*pooled(runs, top, "reference", dn, "healthy")[:2]) for dn in DIAGNOSERS]
    top_gaps = []
    for dn in DIAGNOSERS:
        for key in ("healthy", *(f"{x:g}" for x in SIZES_DEG)):
            a, n, _ = pooled(runs, top, base_kn, dn, key)
            b, nr, _ = pooled(runs, top, "reference", dn, key)
            if n and nr:
                top_gaps.append(abs(_pct(a, n) - _pct(b, nr)))
    verdict = ("; the tracker's limit, not the commissioning's" if top_gaps and max(top_gaps) <= GOAL_01_POINTS
               else "")
    return ["## Reading the tables", "",
            f"Knowing only the nominal arm, every diagnoser calls {_fmt(min(nominal_fa))} to {_fmt(max(nominal_fa))} % of "
            "the healthy samples faulty: the arm's factory deviations are the size of the faults. After commissioning "
            f"from {man['base_length_s']:g} s, every pooled rate of every diagnoser at every noise level is within "
            f"{max(gaps):.2f} points of the same diagnoser on the exact nominal arm (`reference`). At "
            f"{top:g} mm ({man['orientation_noise_deg'][format(top, 'g')]:g} deg) the false alarms are high on the exact "
            f"nominal arm too ({', '.join(f'{dn} {_fmt(v)} %' for dn, v in zip(DIAGNOSERS, ref_fa))}): per sample a "
            f"0.1 deg fault is then within the noise, and `workspace` was trained on noise up to "
            f"{tr['position_mm'][1]:g} mm / {tr['orientation_deg'][1]:g} deg{verdict}."]


def make_report(runs_dir: Path = DEFAULT_RUNS) -> str:
    runs = read_runs(runs_dir)
    man = runs["manifest"]
    arms = len(runs["arms"])
    base_s, base_L = man["base_noise_mm"], man["base_length_s"]
    base_kn = f"commissioned_L{base_L:g}"
    odeg = man["orientation_noise_deg"]
    c0 = runs["scores"][(0, base_s, "nominal", "workspace")]
    lines = [
        "# Commissioning simulated real arms: diagnosis before and after (issue 24, part 6)", "",
        f"Generated by `python experiments/commissioning.py report` from the runs saved below "
        f"`experiments/runs_commissioning` (made by `{man['command']}`: {man['wall_time_s']:.0f} s on one thread). "
        "Every number below comes from those files; none is typed.", "",
        "## How the runs were made", "",
        f"- **Arms**: {arms} simulated real {man['model'].upper()}s, `draw_true_arm(\"{man['model']}\", seed=k)`, "
        f"k = 0 .. {arms - 1}: joint-origin deviations of real factory calibrations' sizes (tool0 moved "
        f"{_range([a['tool_deviation_mm'] for a in runs['arms']], 2, 'f')} mm from the nominal arm's, median over "
        "random configurations).",
        f"- **Tracker**: per arm its own placement, marker and clock, fixed (`arm<k>/arm.json`): "
        f"{_range([math.dist(a['tracker_in_base'][:3], (0, 0, 0)) for a in runs['arms']], 2, 'f')} m from the base, "
        f"marker {_range([100 * math.dist(a['marker_in_tool0'][:3], (0, 0, 0)) for a in runs['arms']], 1, 'f')} cm off "
        f"the flange, its clock {_range([1e3 * a['time_offset_s'] for a in runs['arms']], 1, 'f')} ms ahead of the "
        f"robot's; {man['tracker_hz']:g} Hz, white Gaussian noise per axis: position sigma "
        f"{', '.join(f'{s:g}' for s in man['noises_mm'])} mm with orientation "
        f"{', '.join(format(odeg[format(s, 'g')], 'g') for s in man['noises_mm'])} deg (a fifth, mm -> deg) about the "
        f"marker's axes. The joints: {man['joints_hz']:g} Hz encoders (`actual_q`, {1e3 * man['servo_lag_s']:g} ms "
        f"behind `target_q`), the robot's clock from {man['t0_s']:g} s.",
        f"- **Commissioning** (`ur10fd.io.commissioning.commission`, default options: from the nominal model, the "
        "run's last 20 % held out, the clock searched around 0): one healthy random motion per arm (seed "
        f"{man['commission_motion_seed']} + k, every joint within {man['span_deg']:g} deg of {man['centre_deg']}), "
        f"{', '.join(f'{L:g}' for L in man['lengths_s'])} s long at {base_s:g} mm, and {base_L:g} s at "
        f"{', '.join(f'{s:g}' for s in man['noises_mm'] if s != base_s)} mm. Saved: `commissioning.yaml` "
        "(loads with `load_commissioning`) and `commissioning.json` (or the refusal's line).",
        f"- **Test runs** (never seen by a commissioning or a model): per arm and noise level {man['test_motions']} "
        f"held-out random motions of {man['test_duration_s']:g} s (`ur10fd.sim.motions.Random` with the seeds of "
        f"`heldout_random`'s family, test_seed = {man['test_seed']} + k), each healthy and with each joint faulty by "
        f"{' and by '.join(f'{x:g}' for x in man['sizes_deg'])} deg (a constant offset from the start, + on odd-numbered "
        f"motions, - on even), through the same tracker: {c0['healthy'][0]} healthy, {c0['0.5'][0]} samples "
        f"at 0.5 deg and {c0['0.1'][0]} at 0.1 deg per arm and noise level. The tracker's poses are read with "
        "`read_log` on the robot's clock (the joints interpolated at each tracker sample) and mapped onto tool0.",
        "- **Knowing the arm**: `nominal`: the nominal UR10 with the tracker's true registration, marker and clock "
        "typed in (the tracker known exactly; the arm's factory deviations remain); `calibration`: the arm's own "
        "calibration file (here the true arm exactly) with the true registration, marker and clock; `commissioned`: "
        "the commissioning's arm, registration, marker and clock (from the 60 s run at that noise unless a length is "
        "named); `reference`: the exact nominal arm (a nominal-arm simulation of the same motions through the same "
        "tracker with the same noise, read with the true registration): the same model on the exact nominal arm.",
        f"- **Diagnosers**, per sample (window 1; argmax of the posteriors): `workspace` (shipped, trained on the "
        "nominal UR10, not retrained; `load_diagnoser(\"workspace\", commissioning=...)`, for `calibration` its "
        "robot set to the calibrated arm), `ls` and `bayes` (`make_baseline`) on the arm they know, told the "
        f"tracker's noise and the fault size; their false alarms are those of the {man['healthy_baseline_deg']:g} deg "
        "baseline (the stricter one).",
        "- **Columns**: false alarms = % of healthy samples whose argmax is not `no_fault`; accuracy at a size = % of "
        "faulty samples whose argmax is the faulty joint. Pooled over the arms (exact counts: the last table), the "
        "per-arm range in brackets. Residuals (the commissioning's own, `commissioning.yaml` `residuals`): RMS of the "
        "marker's position distance, divided by sqrt(3) x the tracker's noise per axis (a pose's distance RMS is "
        "sqrt(3) times the noise per axis: 1 is the noise floor); clock-offset error: |estimate - truth|.",
        "- **Not simulated**: the calibration file is the true arm exactly (a real factory calibration has its own "
        "error); the true arm differs from the nominal only in its joint origins (no elasticity, gear or thermal "
        "errors: what a commissioning cannot fit is not here); the tracker's noise is white, Gaussian and the same "
        "everywhere in its volume, without dropouts, outliers, drift or latency jitter; the clock offset is constant; "
        "the marker is rigid; the encoders are exact; every fault is a constant offset from the start.",
        "", *reading(runs), "",
        f"## (a) False alarms and accuracy, {base_s:g} mm tracker, commissioned from {base_L:g} s", "",
        "| diagnoser | knowing the arm | false alarms, % | 0.5 deg right joint, % | 0.1 deg right joint, % |",
        "| --- | --- | --- | --- | --- |",
    ]
    for dn in DIAGNOSERS:
        for kn, label in (("nominal", "nominal"), ("calibration", "calibration"),
                          (base_kn, f"commissioned ({base_L:g} s)"), ("reference", "reference (exact nominal arm)")):
            lines.append(f"| {dn} | {label} | {_cell(runs, base_s, kn, dn, 'healthy')} | "
                         f"{_cell(runs, base_s, kn, dn, '0.5')} | {_cell(runs, base_s, kn, dn, '0.1')} |")
    # (b), (c)
    lines += ["", f"## (b) Commissioning vs the run's length ({base_s:g} mm tracker)", "",
              "Residual columns: range over the arms; the workspace columns: pooled (per-arm range); `reference`: the "
              "exact nominal arm at the same noise.", "", QUALITY_HEAD.format(what="run length s")]
    lines += _quality_rows(runs, [(f"{L:g}", L, base_s) for L in man["lengths_s"]])
    lines += _refusals(runs, [(f"{L:g} s", condition_name(L, base_s)) for L in man["lengths_s"]])
    lines += ["", f"## (c) Commissioning vs the tracker's noise ({base_L:g} s runs)", "",
              QUALITY_HEAD.format(what="tracker noise mm (deg)")]
    lines += _quality_rows(runs, [(f"{s:g} ({odeg[format(s, 'g')]:g})", base_L, s) for s in man["noises_mm"]])
    lines += _refusals(runs, [(f"{s:g} mm", condition_name(base_L, s)) for s in man["noises_mm"]])
    # all noise levels, every diagnoser
    lines += ["", f"## (a') Every diagnoser at every tracker noise (commissioned from {base_L:g} s)", "",
              "| noise mm | diagnoser | knowing | false alarms, % | 0.5 deg, % | 0.1 deg, % |",
              "| --- | --- | --- | --- | --- | --- |"]
    for s in man["noises_mm"]:
        for dn in DIAGNOSERS:
            for kn in ("nominal", "calibration", base_kn, "reference"):
                lines.append(f"| {s:g} | {dn} | {kn} | {_cell(runs, s, kn, dn, 'healthy')} | "
                             f"{_cell(runs, s, kn, dn, '0.5')} | {_cell(runs, s, kn, dn, '0.1')} |")
    # residual on the test motions
    lengths = [L for L in man["lengths_s"]
               if any((k, base_s, f"commissioned_L{L:g}") in runs["residual"] for k in range(arms))]
    lines += ["", "## (e) Residual on the test motions (healthy samples, motions no commissioning saw)", "",
              "RMS of the marker's position distance between the tracker's pose (mapped by the knowing's registration, "
              "marker and clock) and the knowing's arm's prediction, / (sqrt(3) x noise per axis): range over the arms. "
              "`nominal`: the arm's factory deviations remain; 1: the tracker's noise alone.",
              "", "| noise mm | nominal | calibration | " + " | ".join(f"commissioned {L:g} s" for L in lengths)
              + " | reference |", "| --- | --- | --- | " + " | ".join("---" for _ in lengths) + " | --- |"]
    for s in man["noises_mm"]:
        cells = []
        for kn in ["nominal", "calibration"] + [f"commissioned_L{L:g}" for L in lengths] + ["reference"]:
            xs = [runs["residual"][(k, s, kn)]["position_mm"] / (math.sqrt(3) * s) for k in range(arms)
                  if (k, s, kn) in runs["residual"]]
            cells.append(_range(xs, 2, 'f'))
        lines.append(f"| {s:g} | " + " | ".join(cells) + " |")
    # (d) goals
    lines += ["", "## (d) The issue's goals", "",
              "Sample fractions pooled over the arms (the worst arm in brackets); met: the pooled value meets the goal.",
              "", "| goal | measured | met |", "| --- | --- | --- |"]

    def met(ok):
        return "met" if ok else "**not met**"

    def headline(s):
        return ", the headline tracker" if s == base_s else ""

    for s in man["noises_mm"]:
        fa, n, per = pooled(runs, s, base_kn, "workspace", "healthy")
        fr, nr, _ = pooled(runs, s, "reference", "workspace", "healthy")
        if n:
            v = 100 - _pct(fa, n)
            lines.append(f"| healthy samples decided healthy by `workspace` after commissioning from {base_L:g} s, "
                         f"{s:g} mm{headline(s)}: >= {GOAL_HEALTHY:g} % | {_fmt(v)} % ({_fmt(100 - max(per))}); the exact "
                         f"nominal arm: {_fmt(100 - _pct(fr, nr))} % | {met(v >= GOAL_HEALTHY)} |")
    for s in man["noises_mm"]:
        h, n, per = pooled(runs, s, base_kn, "workspace", "0.5")
        hr, nr, _ = pooled(runs, s, "reference", "workspace", "0.5")
        if n:
            v = _pct(h, n)
            lines.append(f"| 0.5 deg faults, right joint (`workspace`, commissioned from {base_L:g} s, {s:g} mm"
                         f"{headline(s)}): >= {GOAL_05:g} % | {_fmt(v)} % ({_fmt(min(per))}); the exact nominal arm: "
                         f"{_fmt(_pct(hr, nr))} % | {met(v >= GOAL_05)} |")
    for s in man["noises_mm"]:
        h, n, per = pooled(runs, s, base_kn, "workspace", "0.1")
        hr, nr, perr = pooled(runs, s, "reference", "workspace", "0.1")
        if n and nr:
            gap = _pct(h, n) - _pct(hr, nr)
            worst = min(a - b for a, b in zip(per, perr)) if len(per) == len(perr) else float("nan")
            lines.append(f"| 0.1 deg faults (`workspace`, commissioned from {base_L:g} s, {s:g} mm{headline(s)}) within "
                         f"{GOAL_01_POINTS:g} points of the "
                         f"same model on the exact nominal arm | {_fmt(_pct(h, n))} % vs {_fmt(_pct(hr, nr))} %: "
                         f"{gap:+.2f} points ({worst:+.2f}) | {met(gap >= -GOAL_01_POINTS)} |")
    done = [c for (k, name), c in sorted(runs["commissioning"].items()) if c.get("refused") is None]
    if done:
        worst = max(done, key=_clock_ms)
        lines.append(f"| clock offset within {GOAL_CLOCK_MS:g} ms (every commissioning that was not refused) | "
                     f"largest error {_clock_ms(worst):.2g} ms (arm {worst['arm']}, {worst['condition']}) | "
                     f"{met(_clock_ms(worst) <= GOAL_CLOCK_MS)} |")
        for unit, what in (("position_mm", "position"), ("orientation_deg", "orientation")):
            worst = max(done, key=lambda c: _ratio(c, unit=unit))
            v = _ratio(worst, unit=unit)
            lines.append(f"| held-out residual after commissioning <= {GOAL_RESIDUAL:g} x the tracker's noise, {what} "
                         f"(every commissioning that was not refused) | at most {v:.2f} x (arm {worst['arm']}, "
                         f"{worst['condition']}) | {met(v <= GOAL_RESIDUAL)} |")
    # the arms
    lines += ["", "## The arms", "",
              "| arm | tool0 from nominal, mm (median) | tracker from the base, m | marker off the flange, cm | clock "
              "offset, ms | commissioning time, s |", "| --- | --- | --- | --- | --- | --- |"]
    for k, a in enumerate(runs["arms"]):
        secs = [runs["commissioning"][(k, condition_name(L, s))]["seconds"] for L, s in conditions()
                if runs["commissioning"][(k, condition_name(L, s))].get("refused") is None]
        lines.append(f"| {k} | {a['tool_deviation_mm']:.2f} | {math.dist(a['tracker_in_base'][:3], (0, 0, 0)):.2f} | "
                     f"{100 * math.dist(a['marker_in_tool0'][:3], (0, 0, 0)):.1f} | {1e3 * a['time_offset_s']:.1f} | "
                     f"{_range(secs, 1, 'f')} |")
    # counts
    lines += ["", "## Counts behind the tables (pooled over the arms)", "",
              f"Healthy samples of `ls` and `bayes`: their {man['healthy_baseline_deg']:g} deg baselines.", "", COUNTS_HEAD]
    for row in counts_rows(runs):
        lines.append("| " + " | ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in row) + " |")
    return "\n".join(lines) + "\n"


def report(runs: Path = DEFAULT_RUNS, out: Path = DEFAULT_REPORT) -> str:
    text = make_report(runs)
    Path(out).write_bytes(text.encode("utf-8"))
    return text


# ============================================================================================
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="commissioning.py", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name in ("run", "report", "all"):
        p = sub.add_parser(name)
        if name in ("run", "all"):
            p.add_argument("--arms", type=int, default=4)
            p.add_argument("--out" if name == "run" else "--runs", type=Path, default=DEFAULT_RUNS, dest="runs")
        if name in ("report", "all"):
            if name == "report":
                p.add_argument("--runs", type=Path, default=DEFAULT_RUNS)
            p.add_argument("--out" if name == "report" else "--report", type=Path, default=DEFAULT_REPORT,
                           dest="report")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.what in ("run", "all"):
        if args.arms < 1:
            ap.error("--arms must be at least 1")
        run(args.arms, args.runs, argv)
    if args.what in ("report", "all"):
        try:
            report(args.runs, args.report)
        except RunFileError as exc:
            print(f"commissioning.py report: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {_rel(args.report)}")
    print(f"commissioning.py {args.what}: {time.perf_counter() - t0:.1f} s wall time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
