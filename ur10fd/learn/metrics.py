"""Posterior and decision stages, and the scores of a classifier (torchmetrics).

Every average is stated explicitly: torchmetrics' defaults differ between classes (accuracy is
``micro``, precision ``macro`` ...). AUROC is exact (``thresholds=None``).

Several faulty joints at once (:func:`multilabel_metrics`: exact match, Hamming loss, per-joint
precision / recall / F1) and offset estimates (:func:`offset_metrics`: MAE and RMSE in degrees)
are scored by hand, every zero-division case stated.
"""

from __future__ import annotations

import math

import torch


def _tm():
    """torchmetrics' classification metrics, imported when first scored: the package pulls in
    scipy.signal and matplotlib (about 45 % of a job's start-up), which a refused command or a
    monitor never needs."""
    import torchmetrics.classification

    return torchmetrics.classification


def posteriors(logits: torch.Tensor) -> torch.Tensor:
    """(B, C) logits -> (B, C) class posteriors (softmax)."""
    return torch.softmax(logits, dim=-1)


def decide(post: torch.Tensor) -> torch.Tensor:
    """(B, C) posteriors -> (B,) predicted class (argmax)."""
    return post.argmax(dim=-1)


def accuracy(logits: torch.Tensor, y: torch.Tensor) -> float:
    """Fraction of samples whose argmax is right (micro accuracy)."""
    return _tm().MulticlassAccuracy(num_classes=logits.shape[-1], average="micro")(logits, y).item()


def classification_metrics(logits: torch.Tensor, y: torch.Tensor) -> dict:
    """All scores of one evaluation set. logits (N, C), y (N,) int64.

    Returns fractions in [0, 1] (``accuracy``, macro ``precision`` / ``recall`` / ``auroc``),
    ``cross_entropy`` (mean over samples, nats), ``cross_entropy_per_element`` (the same divided
    by C: MATLAB's ``crossentropy`` normalisation, comparable with the study's tables),
    ``per_class_recall`` and ``confusion_matrix`` (rows: true class, columns: predicted).
    Non-finite logits are a one-line ``ValueError``, not scores.
    """
    logits = logits.detach().to(torch.float64)
    bad = int((~torch.isfinite(logits).all(dim=-1)).sum()) if logits.numel() else 0
    if bad:
        raise ValueError(f"the logits are not finite on {bad} of {logits.shape[0]} samples; "
                         "refusing to score them (accuracy over NaN posteriors is argmax's class 0)")
    C = logits.shape[-1]
    post = posteriors(logits)
    ce = torch.nn.functional.cross_entropy(logits, y).item()
    return {
        "n_samples": int(y.numel()),
        "accuracy": _tm().MulticlassAccuracy(num_classes=C, average="micro")(post, y).item(),
        "precision": _tm().MulticlassPrecision(num_classes=C, average="macro")(post, y).item(),
        "recall": _tm().MulticlassRecall(num_classes=C, average="macro")(post, y).item(),
        "auroc": _tm().MulticlassAUROC(num_classes=C, average="macro", thresholds=None)(post, y).item(),
        "cross_entropy": ce,
        "cross_entropy_per_element": ce / C,
        "per_class_recall": _tm().MulticlassRecall(num_classes=C, average="none")(post, y).tolist(),
        "confusion_matrix": _tm().MulticlassConfusionMatrix(num_classes=C)(post, y).tolist(),
    }


def roc_curves(logits: torch.Tensor, y: torch.Tensor) -> tuple[list, list]:
    """One-vs-rest ROC per class: (fpr list, tpr list), each entry a 1-D tensor."""
    post = posteriors(logits.detach().to(torch.float64))
    if not bool(torch.isfinite(post).all()):
        raise ValueError("the logits are not finite; refusing to draw ROC curves over them")
    fpr, tpr, _ = _tm().MulticlassROC(num_classes=post.shape[-1], thresholds=None)(post, y)
    return list(fpr), list(tpr)


# --------------------------------------------------------------------------------------------
# Several faulty joints at once (multi-label) and fault sizes (regression)
# --------------------------------------------------------------------------------------------
def logit_threshold(threshold: float) -> float:
    """The logit of a probability threshold in (0, 1): ``p >= threshold`` is ``logit >= this``."""
    return math.log(threshold / (1.0 - threshold))


def _ratio(num: torch.Tensor, den: torch.Tensor, empty: torch.Tensor) -> torch.Tensor:
    """num / den, where den == 0: 1 if ``empty`` (nothing to find, nothing found) else 0."""
    safe = torch.where(den > 0, den, torch.ones_like(den))
    return torch.where(den > 0, num / safe, empty.to(num.dtype))


def multilabel_decision_metrics(pred: torch.Tensor, truth: torch.Tensor) -> dict:
    """Scores of faulty-joint decisions ``pred`` against ``truth``, both (N, dof) bool.

    ``exact_match``: the fraction of samples whose whole subset is right; ``hamming_loss``: the
    fraction of wrong (sample, joint) decisions; per joint ``precision = TP / (TP + FP)``,
    ``recall = TP / (TP + FN)``, ``F1 = 2 TP / (2 TP + FP + FN)``, each 1 for a joint with neither
    a true nor a predicted fault (nothing to find, nothing found) and 0 where only its
    denominator's other terms are 0; ``macro_f1`` their mean, ``micro_f1`` from the pooled counts;
    ``exact_match_by_n_faulty``: exact match among the samples with 0, 1, 2 ... truly faulty
    joints (keys are the counts as text, only counts that occur), with ``n_by_n_faulty``.
    """
    pred, truth = pred.bool(), truth.bool()
    if pred.shape != truth.shape or pred.ndim != 2:
        raise ValueError(f"decisions and truth must both be (N, dof), got {tuple(pred.shape)} and {tuple(truth.shape)}")
    n = pred.shape[0]
    tp = (pred & truth).sum(0).to(torch.float64)
    fp = (pred & ~truth).sum(0).to(torch.float64)
    fn = (~pred & truth).sum(0).to(torch.float64)
    none = (tp + fp + fn) == 0
    precision, recall = _ratio(tp, tp + fp, none), _ratio(tp, tp + fn, none)
    f1 = _ratio(2 * tp, 2 * tp + fp + fn, none)
    TP, FP, FN = float(tp.sum()), float(fp.sum()), float(fn.sum())
    exact = (pred == truth).all(1)
    count = truth.sum(1)
    by_n = {str(int(k)): float(exact[count == k].double().mean()) for k in torch.unique(count)}
    return {
        "n_samples": int(n),
        "exact_match": float(exact.double().mean()) if n else float("nan"),
        "hamming_loss": float((pred != truth).double().mean()) if n else float("nan"),
        "per_joint_precision": precision.tolist(),
        "per_joint_recall": recall.tolist(),
        "per_joint_f1": f1.tolist(),
        "macro_f1": float(f1.mean()),
        "micro_f1": 2 * TP / (2 * TP + FP + FN) if (TP + FP + FN) > 0 else 1.0,
        "exact_match_by_n_faulty": by_n,
        "n_by_n_faulty": {str(int(k)): int((count == k).sum()) for k in torch.unique(count)},
    }


def multilabel_metrics(logits: torch.Tensor, truth: torch.Tensor, threshold: float = 0.5) -> dict:
    """All scores of one multi-label evaluation set: logits (N, dof) (one sigmoid per joint),
    truth (N, dof) bool or 0/1; a joint is called faulty where its probability is >= ``threshold``.
    :func:`multilabel_decision_metrics` plus ``bce`` (mean binary cross-entropy per element,
    nats). Non-finite logits are a one-line ``ValueError``."""
    logits = logits.detach().to(torch.float64)
    bad = int((~torch.isfinite(logits).all(dim=-1)).sum()) if logits.numel() else 0
    if bad:
        raise ValueError(f"the logits are not finite on {bad} of {logits.shape[0]} samples; refusing to score them")
    truth = truth.detach()
    out = multilabel_decision_metrics(logits >= logit_threshold(threshold), truth > 0.5)
    out["bce"] = float(torch.nn.functional.binary_cross_entropy_with_logits(logits, truth.to(torch.float64))) \
        if logits.numel() else float("nan")
    return out


def offset_metrics(pred_deg: torch.Tensor, true_deg: torch.Tensor) -> dict:
    """Scores of offset estimates (N, dof) deg against the true offsets (N, dof) deg: ``mae_deg``
    and ``rmse_deg`` over every (sample, joint), ``max_abs_error_deg``, per joint
    ``per_joint_mae_deg`` / ``per_joint_rmse_deg``, and the MAE over the truly faulty
    (``mae_faulty_deg``, true offset != 0) and healthy (``mae_healthy_deg``) entries (NaN where
    there are none). Non-finite estimates are a one-line ``ValueError``."""
    pred, true = pred_deg.detach().to(torch.float64), true_deg.detach().to(torch.float64)
    if pred.shape != true.shape or pred.ndim != 2:
        raise ValueError(f"offset estimates and truth must both be (N, dof), got {tuple(pred.shape)} and {tuple(true.shape)}")
    bad = int((~torch.isfinite(pred).all(dim=-1)).sum()) if pred.numel() else 0
    if bad:
        raise ValueError(f"the offset estimates are not finite on {bad} of {pred.shape[0]} samples; refusing to score them")
    err = (pred - true).abs()
    faulty = true != 0

    def mean(x):
        return float(x.mean()) if x.numel() else float("nan")

    return {
        "n_samples": int(pred.shape[0]),
        "mae_deg": mean(err),
        "rmse_deg": math.sqrt(mean(err * err)) if err.numel() else float("nan"),
        "max_abs_error_deg": float(err.max()) if err.numel() else float("nan"),
        "per_joint_mae_deg": err.mean(0).tolist(),
        "per_joint_rmse_deg": (err * err).mean(0).sqrt().tolist(),
        "mae_faulty_deg": mean(err[faulty]),
        "mae_healthy_deg": mean(err[~faulty]),
    }


# --------------------------------------------------------------------------------------------
# Calibration of a classifier's posteriors: expected calibration error, reliability bins
# --------------------------------------------------------------------------------------------
#: The reliability bins of metrics.json's ``ece`` (equal-mass: each holds N / 15 samples, +-1).
ECE_BINS = 15
#: How ``ece``'s bins are cut: ``equal_mass`` (quantiles of the confidence) or ``equal_width``.
ECE_BINNING = "equal_mass"


def reliability(post: torch.Tensor, y: torch.Tensor, n_bins: int = ECE_BINS, binning: str = ECE_BINNING) -> dict:
    """The top-label reliability of posteriors ``post`` (N, C) against labels ``y`` (N,): the
    confidence ``max_c post`` and whether its argmax is right, in ``n_bins`` bins of the
    confidence, and the expected calibration error ``ece = sum_b n_b / N |accuracy_b -
    confidence_b|``.

    ``binning``: ``equal_mass`` (default; the samples sorted by confidence, a stable sort, cut
    into ``n_bins`` runs of N / n_bins samples, +-1: a well-trained classifier's confidences
    crowd near 1, where equal-width bins would put nearly every sample into the last bin) or
    ``equal_width`` (``[k / n_bins, (k + 1) / n_bins)``, the last closed). Returns ``ece``,
    ``n_samples``, ``n_bins``, ``binning`` and ``bins``: per non-empty bin ``lo`` / ``hi`` (its
    confidence range), ``n``, ``confidence`` (mean), ``accuracy``. N = 0: ``ece`` NaN, no bins."""
    if binning not in ("equal_mass", "equal_width"):
        raise ValueError(f"binning={binning!r} is not allowed: must be equal_mass or equal_width")
    if isinstance(n_bins, bool) or not isinstance(n_bins, int) or n_bins < 1:
        raise ValueError(f"n_bins must be an integer >= 1, got {n_bins!r}")
    post = post.detach().to(torch.float64)
    if post.ndim != 2 or y.shape != (post.shape[0],):
        raise ValueError(f"posteriors must be (N, C) and labels (N,), got {tuple(post.shape)} and {tuple(y.shape)}")
    if post.numel() and not bool(torch.isfinite(post).all()):
        raise ValueError("the posteriors are not finite; refusing to score their calibration")
    N = post.shape[0]
    out = {"binning": binning, "n_bins": n_bins, "n_samples": int(N), "ece": float("nan"), "bins": []}
    if N == 0:
        return out
    conf, pred = post.max(dim=-1)
    right = (pred == y.to(pred.device)).to(torch.float64)
    if binning == "equal_mass":
        order = torch.sort(conf, stable=True).indices
        groups = [g for g in torch.tensor_split(order, n_bins) if g.numel()]
    else:
        which = torch.clamp((conf * n_bins).floor().to(torch.int64), 0, n_bins - 1)
        groups = [torch.nonzero(which == k).flatten() for k in range(n_bins)]
        groups = [g for g in groups if g.numel()]
    ece = 0.0
    for g in groups:
        c, r = conf[g], right[g]
        mc, acc = float(c.mean()), float(r.mean())
        ece += g.numel() / N * abs(acc - mc)
        out["bins"].append({"lo": float(c.min()), "hi": float(c.max()), "n": int(g.numel()), "confidence": mc,
                            "accuracy": acc})
    out["ece"] = ece
    return out


def expected_calibration_error(post: torch.Tensor, y: torch.Tensor, n_bins: int = ECE_BINS,
                               binning: str = ECE_BINNING) -> float:
    """:func:`reliability`'s ``ece`` (top-label, ``n_bins`` bins, equal-mass by default)."""
    return reliability(post, y, n_bins, binning)["ece"]
