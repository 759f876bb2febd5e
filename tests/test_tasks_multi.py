"""Multi-label, fault-size and combined tasks: targets (from masks or from a plant batch with
offsets), losses and scores against hand computations, decode's fixed names, the trainer on them."""

import math
from types import SimpleNamespace

import pytest
import torch
import torch.nn.functional as F

from ur10fd.config.components import build
from ur10fd.config.compose import compose_config
from ur10fd.learn.data import FixedBatches
from ur10fd.learn.metrics import multilabel_decision_metrics, offset_metrics
from ur10fd.learn.models import build_model
from ur10fd.learn.tasks import TASKS, FaultHeads, FaultMultilabel, FaultSize, get_task
from ur10fd.learn.trainer import Trainer
from ur10fd.sim.faults import Multi, joint_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

#: four samples, three joints: truth and the decisions of a hand-checked example
TRUTH = torch.tensor([[1, 0, 0], [1, 1, 0], [0, 0, 0], [0, 1, 1]], dtype=torch.bool)
PRED = torch.tensor([[1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 1]], dtype=torch.bool)


def test_multilabel_decision_scores_by_hand():
    s = multilabel_decision_metrics(PRED, TRUTH)
    assert s["n_samples"] == 4 and s["exact_match"] == 0.5  # rows 0 and 3
    assert s["hamming_loss"] == pytest.approx(2 / 12)  # (1, joint 2) missed, (2, joint 3) false alarm
    # joint 1: TP 2; joint 2: TP 1, FN 1; joint 3: TP 1, FP 1
    assert s["per_joint_precision"] == pytest.approx([1.0, 1.0, 0.5])
    assert s["per_joint_recall"] == pytest.approx([1.0, 0.5, 1.0])
    assert s["per_joint_f1"] == pytest.approx([1.0, 2 / 3, 2 / 3])
    assert s["macro_f1"] == pytest.approx((1 + 2 / 3 + 2 / 3) / 3)
    assert s["micro_f1"] == pytest.approx(2 * 4 / (2 * 4 + 1 + 1))
    assert s["exact_match_by_n_faulty"] == {"0": 0.0, "1": 1.0, "2": 0.5} and s["n_by_n_faulty"] == {"0": 1, "1": 1, "2": 2}
    # a joint that is never faulty and never called faulty: perfect; only false alarms: 0
    quiet = multilabel_decision_metrics(torch.zeros(3, 2, dtype=torch.bool), torch.zeros(3, 2, dtype=torch.bool))
    assert quiet["per_joint_f1"] == [1.0, 1.0] and quiet["exact_match"] == 1.0 and quiet["micro_f1"] == 1.0
    alarm = multilabel_decision_metrics(torch.tensor([[True]]), torch.tensor([[False]]))
    assert alarm["per_joint_precision"] == [0.0] and alarm["per_joint_recall"] == [0.0] and alarm["per_joint_f1"] == [0.0]


def test_fault_multilabel_targets_loss_scores_and_decode():
    t = get_task("fault_multilabel")
    assert isinstance(t, FaultMultilabel) and t.n_outputs(6) == 6 and t.output_names(3) == ["joint1", "joint2", "joint3"]
    y = t.targets(TRUTH)
    assert y.dtype == torch.float32 and torch.equal(y, TRUTH.float())
    logits = torch.where(PRED, 2.0, -2.0)  # the example's decisions
    logits[1, 1] = -0.1  # a near miss: p = 0.475 < 0.5
    ref = -sum(math.log(1 / (1 + math.exp(-x))) if yy else math.log(1 - 1 / (1 + math.exp(-x)))
               for x, yy in zip(logits.flatten().tolist(), y.flatten().tolist())) / 12
    assert float(t.loss(logits, y)) == pytest.approx(ref, rel=1e-6)
    assert t.headline(logits, y) == 0.5
    s = t.scores(logits, y)
    assert s["exact_match"] == 0.5 and s["per_joint_f1"] == pytest.approx([1.0, 2 / 3, 2 / 3])
    assert s["bce"] == pytest.approx(ref, rel=1e-6)
    assert get_task("fault_multilabel").headline(torch.zeros(1, 3), torch.ones(1, 3)) == 1.0  # p = 0.5 >= threshold
    strict = FaultMultilabel(threshold=0.6)
    assert strict.headline(logits, y) == 0.5 and strict.scores(torch.full((1, 3), 0.3), torch.ones(1, 3))["exact_match"] == 0.0
    d = t.decode(logits)
    assert set(d) == {"joint_prob"} and torch.allclose(d["joint_prob"], torch.sigmoid(logits))
    bad = logits.clone()
    bad[1, 0] = float("nan")
    with pytest.raises(ValueError, match="the logits are not finite on 1 of 4 samples"):
        t.scores(bad, y)


def test_fault_size_needs_offsets_and_scores_by_hand(robot):
    t = get_task("fault_size")
    assert isinstance(t, FaultSize) and t.n_outputs(6) == 6 and t.output_names(2) == ["joint1", "joint2"]
    with pytest.raises(ValueError, match="task fault_size needs each joint's offset, not only the faulty-joint masks"):
        t.targets(TRUTH)
    with pytest.raises(ValueError, match="give targets_from a batch with offset_deg"):
        t.targets_from(SimpleNamespace(mask=TRUTH))
    s = Plant(robot, Multi()).draw(make_trajectory("linear"), 200, torch.Generator().manual_seed(0))
    y = t.targets_from(s)
    assert y.dtype == torch.float32 and torch.allclose(y.double(), s.offset_deg, atol=1e-6)
    assert (y[s.mask] != 0).all() and (y[~s.mask] == 0).all()
    true = torch.tensor([[0.5, 0.0], [0.0, -0.2]])
    out = torch.tensor([[0.52, 0.1], [0.0, 0.3]])  # errors 0.02, 0.1, 0, 0.5
    beta = 0.05
    smooth = [0.5 * 0.02 ** 2 / beta, 0.1 - 0.5 * beta, 0.0, 0.5 - 0.5 * beta]
    assert float(t.loss(out, true)) == pytest.approx(sum(smooth) / 4, rel=1e-5)
    assert float(FaultSize(loss="mse").loss(out, true)) == pytest.approx((0.02 ** 2 + 0.01 + 0.25) / 4, rel=1e-5)
    assert float(FaultSize(loss="l1").loss(out, true)) == pytest.approx(0.62 / 4, rel=1e-5)
    assert t.headline(out, true) == pytest.approx(0.62 / 4, rel=1e-6)
    m = t.scores(out, true)
    assert m["mae_deg"] == pytest.approx(0.155, rel=1e-6) and m["max_abs_error_deg"] == pytest.approx(0.5, rel=1e-6)
    assert m["rmse_deg"] == pytest.approx(math.sqrt((0.02 ** 2 + 0.01 + 0.25) / 4), rel=1e-6)
    assert m["per_joint_mae_deg"] == pytest.approx([0.01, 0.3], rel=1e-6)
    assert m["mae_faulty_deg"] == pytest.approx(0.26, rel=1e-6) and m["mae_healthy_deg"] == pytest.approx(0.05, rel=1e-6)
    assert set(t.decode(out)) == {"offset_deg"} and torch.equal(t.decode(out)["offset_deg"], out)
    assert offset_metrics(torch.zeros(0, 2), torch.zeros(0, 2))["n_samples"] == 0


def test_fault_heads_splits_sums_its_losses_and_decodes_all_three():
    t = get_task("fault_heads")
    assert isinstance(t, FaultHeads) and t.n_outputs(3) == 10 and len(t.output_names(3)) == 10
    assert t.output_names(2) == ["no_fault", "joint1", "joint2", "joint1_faulty", "joint2_faulty",
                                 "joint1_offset_deg", "joint2_offset_deg"]
    mask = torch.stack([joint_mask(j, 3) for j in (0, 2, [1, 3])])
    off = torch.tensor([[0.0, 0, 0], [0, -0.4, 0], [0.3, 0, 0.7]])
    y = t.targets_from(SimpleNamespace(mask=mask, offset_deg=off))
    assert y.shape == (3, 7) and y[:, 0].tolist() == [0, 2, -1]  # several faulty joints: no class
    parts = t.split_targets(y)
    assert torch.equal(parts["mask"], mask.float()) and torch.equal(parts["offset_deg"], off)
    with pytest.raises(ValueError, match="task fault_heads needs each joint's offset"):
        t.targets(mask)
    g = torch.Generator().manual_seed(0)
    out = torch.randn(3, 10, generator=g)
    o = t.split_outputs(out)
    assert o["class"].shape == (3, 4) and o["multilabel"].shape == (3, 3) and o["size"].shape == (3, 3)
    ref = (F.cross_entropy(o["class"][:2], torch.tensor([0, 2])) + F.binary_cross_entropy_with_logits(o["multilabel"], mask.float())
           + F.smooth_l1_loss(o["size"], off, beta=0.05))
    assert float(t.loss(out, y)) == pytest.approx(float(ref), rel=1e-6)
    weighted = FaultHeads(class_weight=0.0, multilabel_weight=2.0, size_weight=0.5)
    ref_w = 2 * F.binary_cross_entropy_with_logits(o["multilabel"], mask.float()) + 0.5 * F.smooth_l1_loss(o["size"], off, beta=0.05)
    assert float(weighted.loss(out, y)) == pytest.approx(float(ref_w), rel=1e-6)
    assert float(t.loss(out[2:], y[2:])) == pytest.approx(float(  # no single-fault sample: no class term
        F.binary_cross_entropy_with_logits(o["multilabel"][2:], mask[2:].float()) + F.smooth_l1_loss(o["size"][2:], off[2:], beta=0.05)), rel=1e-6)
    s = t.scores(out, y)
    assert set(s) == {"accuracy", "exact_match", "mae_deg", "class", "multilabel", "size"}
    assert s["class"]["n_samples"] == 2 and s["multilabel"]["n_samples"] == 3
    assert s["mae_deg"] == pytest.approx(float((o["size"] - off).abs().mean()), rel=1e-6)
    assert t.headline(out, y) == s["exact_match"]
    d = t.decode(out)
    assert set(d) == {"posteriors", "joint_prob", "offset_deg"}
    assert d["posteriors"].shape == (3, 4) and torch.allclose(d["posteriors"].sum(1), torch.ones(3))
    with pytest.raises(ValueError, match="fault_heads outputs must have 3 dof \\+ 1 columns, got 9"):
        t.split_outputs(out[:, :9])


def test_decode_names_of_every_task_and_the_default_targets_from():
    names = {"fault_class": {"posteriors"}, "fault_multilabel": {"joint_prob"}, "fault_size": {"offset_deg"},
             "fault_heads": {"posteriors", "joint_prob", "offset_deg"}}
    assert set(TASKS.names()) == set(names)
    for name, keys in names.items():
        t = get_task(name)
        assert set(t.decode(torch.zeros(2, t.n_outputs(6)))) == keys
    cls = get_task("fault_class")
    masks = torch.stack([joint_mask(j, 6) for j in (0, 4)])
    assert torch.equal(cls.targets_from(SimpleNamespace(mask=masks)), cls.targets(masks))
    assert torch.allclose(cls.decode(torch.tensor([[0.0, math.log(3.0)]]))["posteriors"], torch.tensor([[0.25, 0.75]]))


@pytest.mark.parametrize("name, params, message", [
    ("fault_multilabel", {"threshold": 1.0}, "threshold must be in (0, 1), got 1.0"),
    ("fault_multilabel", {"threshold": True}, "threshold must be a number in (0, 1)"),
    ("fault_size", {"loss": "huber"}, "loss must be one of smooth_l1, mse, l1; got 'huber'"),
    ("fault_size", {"beta_deg": 0}, "beta_deg must be > 0"),
    ("fault_heads", {"class_weight": -1}, "class_weight must be >= 0"),
    ("fault_heads", {"class_weight": 0, "multilabel_weight": 0, "size_weight": 0}, "must not all be 0"),
    ("fault_size", {"threshold": 0.5}, "task 'fault_size':"),
])
def test_bad_task_parameters_are_refused_in_one_line(name, params, message):
    with pytest.raises(ValueError) as err:
        TASKS.build(name, **params)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_config_builds_the_tasks_with_their_fields():
    t = build("task", compose_config("train", ["task=fault_size", "task.loss=mse"]).task)
    assert isinstance(t, FaultSize) and t.loss_kind == "mse" and t.beta_deg == 0.05
    t = build("task", compose_config("train", ["task=fault_multilabel", "task.threshold=0.7"]).task)
    assert isinstance(t, FaultMultilabel) and t.threshold == 0.7
    t = build("task", compose_config("train", ["task=fault_heads", "task.size_weight=3"]).task)
    assert isinstance(t, FaultHeads) and t.weights == (1.0, 1.0, 3.0)


@pytest.mark.parametrize("name", ["fault_multilabel", "fault_size", "fault_heads"])
def test_the_trainer_fits_each_task_on_multi_fault_samples(robot, name):
    task = get_task(name)
    s = Plant(robot, Multi(size_deg=[0.5, 1.0])).draw(make_trajectory("linear"), 400, torch.Generator().manual_seed(1))
    # the inputs hold the answer (the offsets themselves): this checks the task's plumbing, not a model
    X = torch.rad2deg(s.q_true_rad - s.q_cmd_rad).float()
    y = task.targets_from(s)
    torch.manual_seed(0)
    model = build_model("mlp", X.shape[1], task.n_outputs(6))
    with torch.no_grad():
        before = float(task.loss(model(X.float()), y))
    opt = torch.optim.Adam(model.parameters(), lr=0.02)
    tr = Trainer(model, opt, FixedBatches(X, y, task.n_outputs(6), batch_size=200), X, y, max_epochs=12, patience=12,
                 task=task)
    tr.fit()
    assert tr.history[-1]["val_loss"] < 0.5 * before, (before, tr.history[-1])
    assert 0 <= tr.history[-1]["val_accuracy"] and len(tr.history) == 12
