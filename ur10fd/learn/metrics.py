"""Posterior and decision stages, and the scores of a classifier (torchmetrics).

Every average is stated explicitly: torchmetrics' defaults differ between classes (accuracy is
``micro``, precision ``macro`` ...). AUROC is exact (``thresholds=None``).
"""

from __future__ import annotations

import torch
from torchmetrics.classification import (
    MulticlassAccuracy,
    MulticlassAUROC,
    MulticlassConfusionMatrix,
    MulticlassPrecision,
    MulticlassRecall,
    MulticlassROC,
)


def posteriors(logits: torch.Tensor) -> torch.Tensor:
    """(B, C) logits -> (B, C) class posteriors (softmax)."""
    return torch.softmax(logits, dim=-1)


def decide(post: torch.Tensor) -> torch.Tensor:
    """(B, C) posteriors -> (B,) predicted class (argmax)."""
    return post.argmax(dim=-1)


def accuracy(logits: torch.Tensor, y: torch.Tensor) -> float:
    """Fraction of samples whose argmax is right (micro accuracy)."""
    return MulticlassAccuracy(num_classes=logits.shape[-1], average="micro")(logits, y).item()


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
        "accuracy": MulticlassAccuracy(num_classes=C, average="micro")(post, y).item(),
        "precision": MulticlassPrecision(num_classes=C, average="macro")(post, y).item(),
        "recall": MulticlassRecall(num_classes=C, average="macro")(post, y).item(),
        "auroc": MulticlassAUROC(num_classes=C, average="macro", thresholds=None)(post, y).item(),
        "cross_entropy": ce,
        "cross_entropy_per_element": ce / C,
        "per_class_recall": MulticlassRecall(num_classes=C, average="none")(post, y).tolist(),
        "confusion_matrix": MulticlassConfusionMatrix(num_classes=C)(post, y).tolist(),
    }


def roc_curves(logits: torch.Tensor, y: torch.Tensor) -> tuple[list, list]:
    """One-vs-rest ROC per class: (fpr list, tpr list), each entry a 1-D tensor."""
    post = posteriors(logits.detach().to(torch.float64))
    if not bool(torch.isfinite(post).all()):
        raise ValueError("the logits are not finite; refusing to draw ROC curves over them")
    fpr, tpr, _ = MulticlassROC(num_classes=post.shape[-1], thresholds=None)(post, y)
    return list(fpr), list(tpr)
