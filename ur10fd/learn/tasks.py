"""Task stage: what the model is asked, from the faulty-joint masks to targets, loss and scores.

A task kind is a registered :class:`Task`: the number of model outputs for a robot, the targets
of a batch of faulty-joint masks (N, dof), the training loss, the per-epoch validation headline
and the full scores of an evaluation set. ``fault_class`` is the study's task: one of 1 + dof
classes (0 = no fault, j = joint j), softmax posteriors, cross-entropy. ``fault_multilabel``: any
subset of the joints faulty, a sigmoid per joint, binary cross-entropy. ``fault_size``: each
joint's offset in degrees (true minus commanded angle: a joint that lags reads negative),
smooth L1 / MSE / L1. ``fault_heads``: one model answering all three, its outputs the three
heads side by side (:meth:`FaultHeads.split_outputs`), its loss their weighted sum.

Targets: :meth:`Task.targets` takes the faulty-joint masks (N, dof) alone; :meth:`Task.targets_from`
takes a batch that carries more (anything with ``mask`` and, for the sizes, ``offset_deg``
(N, dof): a :class:`ur10fd.sim.plant.PlantSamples`), by default ``targets(batch.mask)``; the tasks
that need the offsets (``fault_size``, ``fault_heads``) refuse ``targets(mask)`` in one line.

Each task's :meth:`Task.decode` turns model outputs into named results under fixed names:
``posteriors`` (N, dof + 1), ``joint_prob`` (N, dof), ``offset_deg`` (N, dof), whichever the task
answers (what ``Diagnoser.diagnose`` returns for a model trained on it).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ur10fd import _checks
from ur10fd.learn.metrics import (
    classification_metrics,
    logit_threshold,
    multilabel_metrics,
    offset_metrics,
)
from ur10fd.registry import Registry
from ur10fd.sim.faults import label_from_mask

TASKS: Registry = Registry("task")


class Task:
    """Base class of a task kind (stateless; one instance per kind).

    How a training job presents it (class attributes): ``headline_key``, the key of
    :meth:`scores` that :meth:`headline` computes (the progress bar's, TensorBoard's
    ``<headline_key>/val`` and the sweep objective), ``headline_label`` (a figure's axis),
    ``headline_percent`` (shown x 100 with a %), ``higher_is_better``; ``loss_label``; and
    ``summary_keys``, the scalar scores written to TensorBoard's hparams entry."""

    name: str = ""
    headline_key: str = "accuracy"
    headline_label: str = "accuracy (%)"
    headline_percent: bool = True
    higher_is_better: bool = True
    loss_label: str = "loss"
    summary_keys: tuple = ()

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

    def targets_from(self, batch) -> torch.Tensor:
        """The targets of a batch that carries more than the masks: anything with ``mask``
        (N, dof) bool and, for a task that needs them, ``offset_deg`` (N, dof) degrees (a
        :class:`ur10fd.sim.plant.PlantSamples`). Default: :meth:`targets` of its mask."""
        return self.targets(batch.mask)

    def decode(self, outputs: torch.Tensor) -> dict:
        """Model outputs (N, n_outputs) -> named results: ``posteriors`` (N, dof + 1),
        ``joint_prob`` (N, dof), ``offset_deg`` (N, dof), those the task answers."""
        raise NotImplementedError

    def encode(self, answers: dict) -> torch.Tensor:
        """The inverse of :meth:`decode`: named answers (a baseline's ``results``: ``posteriors``,
        ``joint_prob``, ``offset_deg``) -> outputs (N, n_outputs) float64 that this task scores as
        its model's (logits from probabilities). One-line ``ValueError`` naming what is missing."""
        raise NotImplementedError

    def named_scores(self, scores: dict, dof: int) -> dict:
        """The per-class / per-joint entries of ``scores`` keyed by name (metrics.json's top
        level: ``per_class_recall`` for a classifier, ``per_joint_f1`` / ``per_joint_mae_deg``
        for the joint tasks); those the task has."""
        return {}

    @classmethod
    def summary(cls, scores: dict) -> str:
        """One line of the test scores (a training job's closing line)."""
        return ", ".join(f"{k} {scores[k]:.4g}" for k in cls.summary_keys if k in scores)


#: Probabilities are clamped to [_P_FLOOR, 1 - _P_FLOOR] before a logit or a log (finite outputs).
_P_FLOOR = 1e-12


def _answer(task: str, answers: dict, name: str) -> torch.Tensor:
    if name not in answers:
        raise ValueError(f"task {task} scores {name}, which these answers do not hold "
                         f"(they have {', '.join(sorted(answers)) or 'nothing'})")
    return torch.as_tensor(answers[name]).to(torch.float64)


def _logit(p: torch.Tensor) -> torch.Tensor:
    return torch.logit(p.clamp(_P_FLOOR, 1 - _P_FLOOR))


def class_log_posteriors(task: str, answers: dict) -> torch.Tensor:
    """(N, dof + 1) log posteriors of the single-fault classes: ``posteriors`` if given, else
    from the per-joint ``joint_prob`` p taken as independent: P(no fault) = prod (1 - p_i),
    P(joint j alone) = p_j prod_{i != j} (1 - p_i), normalised over those dof + 1 classes."""
    if "posteriors" in answers:
        return torch.log(_answer(task, answers, "posteriors").clamp(min=_P_FLOOR))
    p = _answer(task, answers, "joint_prob").clamp(_P_FLOOR, 1 - _P_FLOOR)
    log_off = torch.log1p(-p)
    none = log_off.sum(-1, keepdim=True)
    return torch.log_softmax(torch.cat((none, none - log_off + torch.log(p)), dim=-1), dim=-1)


@TASKS.register("fault_class")
class FaultClass(Task):
    """Which joint is faulty: 1 + dof classes, at most one faulty joint per sample."""

    name = "fault_class"
    loss_label = "cross-entropy"
    summary_keys = ("accuracy", "precision", "recall", "auroc", "cross_entropy")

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

    def decode(self, outputs: torch.Tensor) -> dict:
        return {"posteriors": torch.softmax(outputs, dim=-1)}

    def encode(self, answers: dict) -> torch.Tensor:
        return class_log_posteriors(self.name, answers)

    def named_scores(self, scores: dict, dof: int) -> dict:
        return {"per_class_recall": dict(zip(self.output_names(dof), scores["per_class_recall"]))}

    @classmethod
    def summary(cls, scores: dict) -> str:
        return (f"test accuracy {100 * scores['accuracy']:.2f} %, macro AUC {100 * scores['auroc']:.2f} %, "
                f"cross-entropy {scores['cross_entropy']:.4f}")


def joint_names(dof: int) -> list[str]:
    """``joint1`` .. ``joint<dof>``."""
    return [f"joint{j}" for j in range(1, dof + 1)]


def _probability(name: str, value) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number in (0, 1), got {value!r}")
    v = _checks.finite(name, value)
    if not 0.0 < v < 1.0:
        raise ValueError(f"{name} must be in (0, 1), got {value!r}")
    return v


def _weight(name: str, value) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number >= 0, got {value!r}")
    return _checks.non_negative(name, value)


def _offsets_of(task: str, batch) -> torch.Tensor:
    """``batch.offset_deg`` (N, dof) as float32, or a one-line refusal."""
    off = getattr(batch, "offset_deg", None)
    mask = getattr(batch, "mask", None)
    if off is None:
        raise ValueError(f"task {task} needs each joint's offset: give targets_from a batch with offset_deg (N, dof) "
                         "(a PlantSamples), not only the faulty-joint masks")
    off = torch.as_tensor(off)
    if off.ndim != 2 or (mask is not None and tuple(off.shape) != tuple(mask.shape)):
        raise ValueError(f"offset_deg must be (N, dof) like the mask {tuple(mask.shape) if mask is not None else ''}, "
                         f"got {tuple(off.shape)}")
    return off.to(torch.float32)


class _Binary:
    """The multi-label head's pieces (shared by fault_multilabel and fault_heads)."""

    def __init__(self, threshold: float):
        self.threshold = _probability("threshold", threshold)
        self._logit = logit_threshold(self.threshold)

    def loss(self, outputs, targets):
        return F.binary_cross_entropy_with_logits(outputs, targets.to(outputs.dtype))

    def exact_match(self, outputs, targets) -> float:
        return float(((outputs >= self._logit) == (targets > 0.5)).all(-1).double().mean())


@TASKS.register("fault_multilabel")
class FaultMultilabel(Task):
    """Which joints are faulty, any subset: dof outputs, a sigmoid each (``joint_prob``), binary
    cross-entropy with logits against the masks as 0/1 (mean over samples and joints). A joint
    is called faulty where its probability is >= ``threshold``. Scores
    (:func:`ur10fd.learn.metrics.multilabel_metrics`): exact match (the headline), Hamming loss,
    per-joint precision / recall / F1, exact match by the number of faulty joints."""

    name = "fault_multilabel"
    headline_key = "exact_match"
    headline_label = "exact match (%)"
    loss_label = "binary cross-entropy"
    summary_keys = ("exact_match", "hamming_loss", "macro_f1", "micro_f1", "bce")

    def __init__(self, threshold: float = 0.5):
        self._bin = _Binary(threshold)
        self.threshold = self._bin.threshold

    def n_outputs(self, dof: int) -> int:
        return dof

    def output_names(self, dof: int) -> list[str]:
        return joint_names(dof)

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        return mask.to(torch.float32)

    def loss(self, outputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        return self._bin.loss(outputs, targets)

    def headline(self, outputs: torch.Tensor, targets: torch.Tensor) -> float:
        return self._bin.exact_match(outputs, targets)

    def scores(self, outputs: torch.Tensor, targets: torch.Tensor) -> dict:
        return multilabel_metrics(outputs, targets, self.threshold)

    def decode(self, outputs: torch.Tensor) -> dict:
        return {"joint_prob": torch.sigmoid(outputs)}

    def encode(self, answers: dict) -> torch.Tensor:
        return _logit(_answer(self.name, answers, "joint_prob"))

    def named_scores(self, scores: dict, dof: int) -> dict:
        return _joint_scores(scores, None, dof)

    @classmethod
    def summary(cls, scores: dict) -> str:
        return (f"test exact match {100 * scores['exact_match']:.2f} %, Hamming loss {scores['hamming_loss']:.4f}, "
                f"macro F1 {100 * scores['macro_f1']:.2f} %")


#: The size losses: smooth_l1 (Huber, quadratic under beta_deg), mse, l1; all on degrees.
SIZE_LOSSES = ("smooth_l1", "mse", "l1")


class _Size:
    def __init__(self, loss: str, beta_deg: float):
        self.kind = _checks.one_of("loss", loss, SIZE_LOSSES)
        if isinstance(beta_deg, bool):
            raise ValueError(f"beta_deg must be a number > 0, got {beta_deg!r}")
        self.beta_deg = _checks.positive("beta_deg", beta_deg)

    def loss(self, outputs, targets):
        t = targets.to(outputs.dtype)
        if self.kind == "smooth_l1":
            return F.smooth_l1_loss(outputs, t, beta=self.beta_deg)
        return F.mse_loss(outputs, t) if self.kind == "mse" else F.l1_loss(outputs, t)


@TASKS.register("fault_size")
class FaultSize(Task):
    """How far each joint is off: dof outputs, the offset per joint in degrees (``offset_deg``:
    true minus commanded angle, so a joint that lags reads negative; 0 on a healthy joint).
    ``loss``: ``smooth_l1`` (quadratic under ``beta_deg``, linear above), ``mse`` or ``l1``, the
    mean over samples and joints. Targets need the offsets: :meth:`targets_from` a batch with
    ``offset_deg``. Scores (:func:`ur10fd.learn.metrics.offset_metrics`): MAE and RMSE overall
    and per joint, over faulty and healthy joints; the headline is the MAE in degrees (lower is
    better)."""

    name = "fault_size"
    headline_key = "mae_deg"
    headline_label = "MAE (deg)"
    headline_percent = False
    higher_is_better = False
    loss_label = "size loss (deg)"
    summary_keys = ("mae_deg", "rmse_deg", "max_abs_error_deg", "mae_faulty_deg", "mae_healthy_deg")

    def __init__(self, loss: str = "smooth_l1", beta_deg: float = 0.05):
        self._size = _Size(loss, beta_deg)
        self.loss_kind, self.beta_deg = self._size.kind, self._size.beta_deg

    def n_outputs(self, dof: int) -> int:
        return dof

    def output_names(self, dof: int) -> list[str]:
        return joint_names(dof)

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        raise ValueError("task fault_size needs each joint's offset, not only the faulty-joint masks: use "
                         "targets_from(batch) with a batch that has offset_deg (a PlantSamples)")

    def targets_from(self, batch) -> torch.Tensor:
        return _offsets_of(self.name, batch)

    def loss(self, outputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        return self._size.loss(outputs, targets)

    def headline(self, outputs: torch.Tensor, targets: torch.Tensor) -> float:
        return float((outputs.detach().to(torch.float64) - targets.to(torch.float64)).abs().mean())

    def scores(self, outputs: torch.Tensor, targets: torch.Tensor) -> dict:
        return offset_metrics(outputs, targets)

    def decode(self, outputs: torch.Tensor) -> dict:
        return {"offset_deg": outputs}

    def encode(self, answers: dict) -> torch.Tensor:
        return _answer(self.name, answers, "offset_deg")

    def named_scores(self, scores: dict, dof: int) -> dict:
        return _joint_scores(None, scores, dof)

    @classmethod
    def summary(cls, scores: dict) -> str:
        return f"test offset MAE {scores['mae_deg']:.4g} deg, RMSE {scores['rmse_deg']:.4g} deg"


@TASKS.register("fault_heads")
class FaultHeads(Task):
    """All three questions from one model: outputs ``[class logits (dof + 1) | joint logits (dof)
    | offsets deg (dof)]`` (3 dof + 1, :meth:`split_outputs`), targets ``[class (-1 where several
    joints are faulty) | mask 0/1 (dof) | offset deg (dof)]`` (2 dof + 1, float32,
    :meth:`split_targets`). Loss: ``class_weight`` x cross-entropy over the samples with at most
    one faulty joint (none: 0) + ``multilabel_weight`` x binary cross-entropy + ``size_weight`` x
    the size loss (as ``fault_size``). Scores: each head's under ``class`` (single-fault samples
    only), ``multilabel`` and ``size``, and their headline figures at the top (``accuracy``,
    ``exact_match``, ``mae_deg``); the headline is the multi-label exact match."""

    name = "fault_heads"
    headline_key = "exact_match"
    headline_label = "exact match (%)"
    loss_label = "weighted loss"
    summary_keys = ("accuracy", "exact_match", "mae_deg")

    def __init__(self, threshold: float = 0.5, loss: str = "smooth_l1", beta_deg: float = 0.05,
                 class_weight: float = 1.0, multilabel_weight: float = 1.0, size_weight: float = 1.0):
        self._bin, self._size = _Binary(threshold), _Size(loss, beta_deg)
        self.threshold = self._bin.threshold
        self.weights = tuple(_weight(n, v) for n, v in (("class_weight", class_weight),
                                                        ("multilabel_weight", multilabel_weight),
                                                        ("size_weight", size_weight)))
        if not any(self.weights):
            raise ValueError("class_weight, multilabel_weight and size_weight must not all be 0: the loss would be 0")

    def n_outputs(self, dof: int) -> int:
        return 3 * dof + 1

    def output_names(self, dof: int) -> list[str]:
        from ur10fd.learn.data import class_names

        return class_names(dof) + [f"{n}_faulty" for n in joint_names(dof)] + [f"{n}_offset_deg" for n in joint_names(dof)]

    @staticmethod
    def _dof(width: int, per_joint: int, extra: int, what: str) -> int:
        dof, rest = divmod(width - extra, per_joint)
        if rest or dof < 1:
            raise ValueError(f"fault_heads {what} must have {per_joint} dof + {extra} columns, got {width}")
        return dof

    def split_outputs(self, outputs: torch.Tensor) -> dict:
        """(N, 3 dof + 1) -> ``class`` (N, dof + 1) logits, ``multilabel`` (N, dof) logits, ``size`` (N, dof) deg."""
        d = self._dof(outputs.shape[-1], 3, 1, "outputs")
        return {"class": outputs[..., :d + 1], "multilabel": outputs[..., d + 1:2 * d + 1], "size": outputs[..., 2 * d + 1:]}

    def split_targets(self, targets: torch.Tensor) -> dict:
        """(N, 2 dof + 1) -> ``class`` (N,) int64 (-1: several faulty), ``mask`` (N, dof) 0/1, ``offset_deg`` (N, dof)."""
        d = self._dof(targets.shape[-1], 2, 1, "targets")
        return {"class": targets[..., 0].round().to(torch.int64), "mask": targets[..., 1:d + 1],
                "offset_deg": targets[..., d + 1:]}

    def targets(self, mask: torch.Tensor) -> torch.Tensor:
        raise ValueError("task fault_heads needs each joint's offset, not only the faulty-joint masks: use "
                         "targets_from(batch) with a batch that has offset_deg (a PlantSamples)")

    def targets_from(self, batch) -> torch.Tensor:
        off, mask = _offsets_of(self.name, batch), batch.mask.bool()
        count = mask.sum(-1)
        label = torch.where(count == 0, 0, mask.to(torch.int64).argmax(-1) + 1)
        label = torch.where(count > 1, -1, label)
        return torch.cat((label[:, None].to(torch.float32), mask.to(torch.float32), off), dim=1)

    def loss(self, outputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        o, t = self.split_outputs(outputs), self.split_targets(targets)
        wc, wm, ws = self.weights
        single = t["class"] >= 0
        total = outputs.new_zeros(())
        if wc and bool(single.any()):
            total = total + wc * F.cross_entropy(o["class"][single], t["class"][single])
        if wm:
            total = total + wm * self._bin.loss(o["multilabel"], t["mask"])
        if ws:
            total = total + ws * self._size.loss(o["size"], t["offset_deg"])
        return total

    def headline(self, outputs: torch.Tensor, targets: torch.Tensor) -> float:
        return self._bin.exact_match(self.split_outputs(outputs)["multilabel"], self.split_targets(targets)["mask"])

    def scores(self, outputs: torch.Tensor, targets: torch.Tensor) -> dict:
        o, t = self.split_outputs(outputs.detach()), self.split_targets(targets)
        single = t["class"] >= 0
        cls = classification_metrics(o["class"][single], t["class"][single]) if bool(single.any()) else {"n_samples": 0}
        ml = multilabel_metrics(o["multilabel"], t["mask"], self.threshold)
        size = offset_metrics(o["size"], t["offset_deg"])
        return {"accuracy": cls.get("accuracy", float("nan")), "exact_match": ml["exact_match"],
                "mae_deg": size["mae_deg"], "class": cls, "multilabel": ml, "size": size}

    def decode(self, outputs: torch.Tensor) -> dict:
        o = self.split_outputs(outputs)
        return {"posteriors": torch.softmax(o["class"], dim=-1), "joint_prob": torch.sigmoid(o["multilabel"]),
                "offset_deg": o["size"]}

    def encode(self, answers: dict) -> torch.Tensor:
        return torch.cat((class_log_posteriors(self.name, answers), _logit(_answer(self.name, answers, "joint_prob")),
                          _answer(self.name, answers, "offset_deg")), dim=-1)

    def named_scores(self, scores: dict, dof: int) -> dict:
        from ur10fd.learn.data import class_names

        out = {}
        if "per_class_recall" in scores["class"]:
            out["per_class_recall"] = dict(zip(class_names(dof), scores["class"]["per_class_recall"]))
        return out | _joint_scores(scores["multilabel"], scores["size"], dof)

    @classmethod
    def summary(cls, scores: dict) -> str:
        return (f"test exact match {100 * scores['exact_match']:.2f} %, single-fault accuracy "
                f"{100 * scores['accuracy']:.2f} %, offset MAE {scores['mae_deg']:.4g} deg")


def _joint_scores(multilabel, size, dof: int) -> dict:
    names = joint_names(dof)
    out = {}
    if multilabel is not None:
        out["per_joint_f1"] = dict(zip(names, multilabel["per_joint_f1"]))
    if size is not None:
        out["per_joint_mae_deg"] = dict(zip(names, size["per_joint_mae_deg"]))
    return out


def get_task(name: str) -> Task:
    return TASKS.get(name)()


def task_from_node(node) -> Task:
    """The task a (plain) config's ``task`` node names, built with its fields (a plain string or
    none: that kind with its defaults; none at all: ``fault_class``, the study's); a bad node is
    a one-line ``ValueError``."""
    if node is None:
        node = {"name": "fault_class"}
    if isinstance(node, str):
        node = {"name": node}
    if not isinstance(node, dict) or not isinstance(node.get("name"), str):
        raise ValueError(f"task must name a task kind ({', '.join(TASKS.names())}), got {node!r}"[:300])
    fields = {k: v for k, v in node.items() if k != "name"}
    try:
        return TASKS.build(node["name"], **fields)
    except ValueError as exc:
        raise ValueError(f"task={node['name']}: {exc}") from None


def headline_objective(task_name: str, scores: dict) -> float:
    """A sweep's objective from one split's scores: the task's headline, negated where lower is
    better (an optimiser that maximises it then minimises e.g. the offset MAE)."""
    cls = TASKS.get(task_name)
    v = float(scores[cls.headline_key])
    return v if cls.higher_is_better else -v
