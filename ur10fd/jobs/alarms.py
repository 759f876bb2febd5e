"""Alarm thresholds for ``decision=cusum``: simulate healthy motion of a model's own scenario,
sum its evidence as the monitor would, and fit the threshold for the operator's false-alarm rate.

The evidence is the per-sample log-likelihood ratio against no fault of the posteriors the
monitor decides on (:func:`ur10fd.online.decision.posterior_llr`, the prior they carry divided
out: a checkpoint's calibration's, uniform for a baseline). The healthy motion is one long
stream on the monitor's clock: ``healthy_hours`` of the scenario's motions back to back (a
``random`` trajectory's fresh motions, :meth:`~ur10fd.sim.motions.Random.resample`, seeds from
:data:`HEALTHY_SEED` on; a fixed path repeated with fresh noise), at the stream's rate, no
fault; :func:`ur10fd.online.change.threshold_for_rate` fits the threshold on it with renewal.
"""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from ur10fd.online.change import ThresholdFit, threshold_for_rate
from ur10fd.online.decision import posterior_llr

#: The first seed of the healthy motions a threshold is fitted on (far from training's and the test sets').
HEALTHY_SEED = 1 << 20


def log_prior(diagnoser, n_classes: int) -> np.ndarray:
    """(C,) the log prior the diagnoser's posteriors carry: its posterior calibration's (the
    training set's class frequencies), uniform for a baseline or a model without one."""
    cal = getattr(diagnoser, "calibration", None)
    if cal is None or not hasattr(cal, "log_prior"):
        return np.zeros(n_classes)
    return cal.log_prior(n_classes).numpy()


def _posteriors(diagnoser, q: torch.Tensor, pose: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    out = diagnoser.diagnose(q, pose, t)
    return out["posteriors"] if isinstance(out, dict) else out


def healthy_evidence(diagnoser, sc, sample_hz: float, hours: float, prior: np.ndarray) -> tuple[np.ndarray, dict]:
    """(1, N, dof) the evidence of ``hours`` of healthy motion of the scenario ``sc`` at
    ``sample_hz``, and what it was made of (motions, samples, seconds)."""
    t0 = time.perf_counter()
    plant = sc.plant()
    dof = plant.dof
    traj = sc.trajectory
    resample = getattr(traj, "resample", None)
    need = hours * 3600.0
    parts, seconds, k = [], 0.0, 0
    none = torch.zeros(1, dof, dtype=torch.bool)
    while seconds < need:
        motion = resample(HEALTHY_SEED + k) if resample is not None else traj
        s = plant.along(motion, sample_hz, none, torch.Generator().manual_seed(HEALTHY_SEED + k))
        post = _posteriors(diagnoser, s.q_cmd_rad, s.pose, s.t_s)
        parts.append(posterior_llr(post.numpy(), prior))
        seconds += len(s) / sample_hz
        k += 1
    llr = np.concatenate(parts)[None]
    made = {"motions": k, "samples": int(llr.shape[1]), "hours": seconds / 3600.0,
            "trajectory": type(traj).__name__.lower(), "fresh_motions": resample is not None,
            "measurement": sc.measurement.describe(), "seconds": round(time.perf_counter() - t0, 3)}
    return llr, made


def fit_threshold(diagnoser, sc, sample_hz: float, false_alarms_per_hour: float, hours: float,
                  n_classes: int) -> tuple[ThresholdFit, dict]:
    """The CUSUM threshold for ``false_alarms_per_hour`` on ``hours`` of the scenario's healthy
    motion (:func:`healthy_evidence`), and the record of it for ``summary.json``."""
    prior = log_prior(diagnoser, n_classes)
    llr, made = healthy_evidence(diagnoser, sc, sample_hz, hours, prior)
    if not np.isfinite(llr).all():
        raise ValueError("the model's evidence on healthy motion is not finite: no threshold can be fitted "
                         "(give decision.threshold=)")
    try:
        fit = threshold_for_rate(torch.from_numpy(llr), sample_hz, false_alarms_per_hour)
    except ValueError as exc:
        raise ValueError(f"decision=cusum cannot fit its threshold on decision.healthy_hours={hours:g}: {exc}; raise "
                         "decision.healthy_hours, or give decision.threshold= (nats)") from None
    return fit, {"healthy": made, "fit": fit.as_dict(), "describe": fit.describe()}


def alarm_rate(n_alarms: int, duration_s: float):
    """Alarms per hour of a run (None for an empty one)."""
    return n_alarms / (duration_s / 3600.0) if duration_s > 0 and math.isfinite(duration_s) else None


def cusum_scores(diagnoser, sc, decision, log_post: torch.Tensor, Y: torch.Tensor, rows, n_classes: int) -> dict:
    """``evaluate decision=cusum``: Page's CUSUM over each scored run (a motion x class, from its first
    sample), on the per-sample log-likelihood ratios of ``log_post`` (N, C) (a classifier's
    calibrated log-posteriors or logits: the normalisation cancels in the ratios) with the prior they
    carry divided out, its threshold ``decision.threshold`` or fitted (:func:`fit_threshold`, on
    healthy motion the runs never saw). metrics.json's ``change``: the threshold and its fit; the
    healthy runs' alarms with renewal (false alarms per hour of healthy motion); per faulty run the
    first alarm (latched): before the fault's first faulty sample a false alarm, on the faulty joint
    a detection (its delay, s), on another joint a wrong one, none a miss."""
    from ur10fd.online.change import cusum_batch, renewal_alarm_counts

    hz = float(sc.sample_hz)
    prior = log_prior(diagnoser, n_classes)
    out = {"kind": "cusum", "false_alarms_per_hour_asked": float(decision.false_alarms_per_hour)}
    if decision.threshold is not None:
        h = float(decision.threshold)
        out.update({"threshold": h, "threshold_from": "decision.threshold"})
    else:
        fit, made = fit_threshold(diagnoser, sc, hz, float(decision.false_alarms_per_hour),
                                  float(decision.healthy_hours), n_classes)
        h = fit.h
        out.update({"threshold": h, "threshold_from": "fitted", **made})
    lp = log_post.to(torch.float64)
    llr = (lp[:, 1:] - lp[:, :1]) - torch.from_numpy(prior[1:] - prior[0])
    healthy_alarms, healthy_s, delays, false, wrong, missed, n_faulty = 0, 0.0, [], 0, 0, 0, 0
    for r in torch.unique(rows.run).tolist():
        idx = torch.nonzero(rows.run == r).flatten()
        x, y = llr[idx], Y[idx]
        faulty = torch.nonzero(y != 0).flatten()
        if len(faulty) == 0:  # a healthy run: every alarm is false, counted with renewal
            healthy_alarms += int(renewal_alarm_counts(x[None], [h])[0])
            healthy_s += len(idx) / hz
            continue
        n_faulty += 1
        first = int(faulty[0])
        a = cusum_batch(x, h)
        k = int(a["alarm"])
        if k < 0:
            missed += 1
        elif k < first:
            false += 1
        elif int(a["joint"]) == int(y[first]):
            delays.append(float(rows.t_s[idx][k] - rows.t_s[idx][first]))
        else:
            wrong += 1
    d = torch.tensor(delays, dtype=torch.float64)
    out.update({
        "healthy_hours": healthy_s / 3600.0, "healthy_alarms": healthy_alarms,
        "false_alarms_per_hour": healthy_alarms / (healthy_s / 3600.0) if healthy_s > 0 else None,
        "faulty_runs": n_faulty, "detected": len(delays), "false_alarm_first": false, "wrong_joint": wrong,
        "missed": missed,
        "delay_s": ({"median": float(d.median()), "p95": float(torch.quantile(d, 0.95)), "max": float(d.max())}
                    if len(delays) else None),
    })
    return out
