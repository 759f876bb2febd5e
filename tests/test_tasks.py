"""Task kinds: targets from faulty-joint masks, the loss the trainer optimises, the scores."""

import pytest
import torch

from ur10fd.jobs.entry import check_overrides
from ur10fd.learn.data import FixedBatches
from ur10fd.learn.models import build_model
from ur10fd.learn.tasks import TASKS, FaultClass, get_task
from ur10fd.learn.trainer import Trainer
from ur10fd.resources import conf_dir
from ur10fd.sim.faults import joint_mask

CONF = str(conf_dir())


def test_fault_class_targets_outputs_and_scores():
    t = get_task("fault_class")
    masks = torch.stack([joint_mask(j, 6) for j in (0, 1, 6)])
    assert t.targets(masks).tolist() == [0, 1, 6]
    assert t.n_outputs(6) == 7 and t.output_names(6)[0] == "no_fault" and t.output_names(2) == ["no_fault", "joint1", "joint2"]
    logits = torch.tensor([[5.0, 0, 0, 0, 0, 0, 0], [0, 5.0, 0, 0, 0, 0, 0], [5.0, 0, 0, 0, 0, 0, 0]])
    s = t.scores(logits, t.targets(masks))
    assert s["accuracy"] == pytest.approx(2 / 3) and t.headline(logits, t.targets(masks)) == pytest.approx(2 / 3)
    with pytest.raises(ValueError, match="multi-label"):
        t.targets(joint_mask([1, 2], 6)[None])


def test_unknown_task_is_one_line():
    assert "fault_class" in TASKS
    with pytest.raises(ValueError, match="task=joint_size is not allowed: must be one of fault_class"):
        check_overrides(["task=joint_size"], "train")


def test_trainer_optimises_the_tasks_loss():
    class Counting(FaultClass):
        calls = 0

        def loss(self, outputs, targets):
            Counting.calls += 1
            return super().loss(outputs, targets)

    X, y = torch.rand(40, 6), torch.arange(40) % 7
    model = build_model("bpnn", 6, 7)
    opt = torch.optim.Adam(model.parameters(), lr=0.01)
    Trainer(model, opt, FixedBatches(X, y, 7, batch_size=20), X, y, max_epochs=3, patience=3, task=Counting()).fit()
    assert Counting.calls == 3 * (2 + 1)  # two batches and one validation per epoch
