"""Task stage: what the model is asked, from the faulty-joint masks to targets, loss and scores.

A task kind is a registered :class:`Task`: the number of model outputs for a robot, the targets
of a batch of faulty-joint masks (N, dof), the training loss, the per-epoch validation headline
and the full scores of an evaluation set. ``fault_class`` is the study's task: one of 1 + dof
classes (0 = no fault, j = joint j), softmax posteriors, cross-entropy. Several faulty joints at
once (multi-label) and fault-size estimation are further kinds.
"""

from __future__ import annotations

import torch
from torch import nn

from ur10fd.learn.metrics import classification_metrics
from ur10fd.registry import Registry
from ur10fd.sim.faults import label_from_mask

TASKS: Registry = Registry("task")


class Task:
    """Base class of a task kind (stateless; one instance per kind)."""

    name: str = ""

    def n_outputs(self, dof: int) -> int:
        raise NotImplementedError

    def output_names(self, dof: int) -> list[str]:
        raise NotImplementedError

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        """(N, dof) bool faulty-joint masks -> (N, ...) targets."""
        raise NotImplementedError

    def loss(self, outputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def headline(self, outputs: torch.Tensor, targets: torch.Tensor) -> float:
        """The one figure shown per validation epoch (progress bar, TensorBoard)."""
        raise NotImplementedError

    def scores(self, outputs: torch.Tensor, targets: torch.Tensor) -> dict:
        """Every score of one evaluation set (metrics.json)."""
        raise NotImplementedError


@TASKS.register("fault_class")
class FaultClass(Task):
    """Which joint is faulty: 1 + dof classes, at most one faulty joint per sample."""

    name = "fault_class"

    def __init__(self):
        self._ce = nn.CrossEntropyLoss()

    def n_outputs(self, dof: int) -> int:
        return dof + 1

    def output_names(self, dof: int) -> list[str]:
        from ur10fd.learn.data import class_names

        return class_names(dof)

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        return label_from_mask(mask)

    def loss(self, outputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        return self._ce(outputs, targets)

    def headline(self, outputs: torch.Tensor, targets: torch.Tensor) -> float:
        return float((outputs.argmax(-1) == targets).double().mean())

    def scores(self, outputs: torch.Tensor, targets: torch.Tensor) -> dict:
        return classification_metrics(outputs, targets)


def get_task(name: str) -> Task:
    return TASKS.get(name)()
