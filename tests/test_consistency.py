"""What a run reports is what ran: the knobs follow the fault, a knob that cannot reach the fault
is refused, a model serves only its own features and arm, and options that would not mean what
they say are refused in one line."""

import pytest

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.jobs.exporting import run_export

TINY = ["freq=50", "trainer.max_epochs=3", "trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false"]


@pytest.fixture(scope="module")
def direct_fault_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("direct") / "run"
    ov = TINY + ["fault.offset_deg=1.0"]
    return jobs.train(compose_config("train", ov), out, ov), out


def _evaluate(ov, out):
    return jobs.evaluate(compose_config("evaluate", ov), out, ov)


def test_the_knobs_report_the_fault_that_ran(direct_fault_run, tmp_path):
    result, out = direct_fault_run
    assert result["config"]["fault_deg"] == 1.0 == result["config"]["fault"]["offset_deg"]
    ckpt = f"checkpoint={out / 'checkpoints' / 'best.pt'}"
    r = _evaluate([ckpt, "figures=false"], tmp_path / "a")
    assert r["scenario"]["fault_deg"] == 1.0 and r["scenario"]["fault"]["offset_deg"] == 1.0
    with pytest.raises(ValueError, match=r"fault_deg=0.1 does not reach the fault: .* give fault.offset_deg= instead"):
        _evaluate([ckpt, "fault_deg=0.1", "figures=false"], tmp_path / "b")
    r = _evaluate([ckpt, "fault.offset_deg=0.1", "figures=false"], tmp_path / "c")
    assert r["scenario"]["fault_deg"] == 0.1 == r["scenario"]["fault"]["offset_deg"]


def test_evaluate_options_that_would_not_mean_what_they_say(tiny_checkpoint, tmp_path):
    with pytest.raises(ValueError, match="which=last needs a ur10fd last.pt checkpoint"):
        _evaluate(["checkpoint=study", "which=last"], tmp_path / "a")
    with pytest.raises(ValueError, match="split=test is the training run's own test split; with freq changed"):
        _evaluate([f"checkpoint={tiny_checkpoint}", "split=test", "freq=200"], tmp_path / "b")


@pytest.mark.parametrize("ov, message", [(["robot=ur5"], "is another robot than the one"),
                                         (["features=pose_quat"], "features=pose_quat cannot be served")])
def test_the_monitor_serves_only_the_models_arm_and_features(ov, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        jobs.run_monitor(compose_config("monitor", ["checkpoint=study", "scopes=false", *ov]), tmp_path / "m")


def test_export_never_writes_into_a_run_folder(direct_fault_run, tmp_path):
    _, out = direct_fault_run
    cfg = compose_config("export", ["checkpoint=study", "check=false", f"out_dir={out}"])
    with pytest.raises(ValueError, match="holds a training or evaluation run"):
        run_export(cfg, tmp_path)
    first = compose_config("export", ["checkpoint=study", "check=false", f"out_dir={tmp_path / 'x'}"])
    run_export(first, tmp_path)
    with pytest.raises(ValueError, match="holds an earlier export; set overwrite=true"):
        run_export(first, tmp_path)


def test_a_diverging_run_stops_at_once_in_one_line():
    import torch

    from ur10fd.learn.data import FixedBatches
    from ur10fd.learn.models import build_model
    from ur10fd.learn.tasks import FaultClass
    from ur10fd.learn.trainer import Trainer

    class Diverging(FaultClass):  # the loss overflows from the third epoch on
        calls = 0

        def loss(self, outputs, targets):
            Diverging.calls += 1
            return super().loss(outputs, targets) * (float("inf") if Diverging.calls > 2 else 1.0)

    torch.manual_seed(0)
    X, y = torch.rand(40, 6), torch.arange(40) % 7
    model = build_model("bpnn", 6, 7)
    trainer = Trainer(model, torch.optim.SGD(model.parameters(), lr=0.01), FixedBatches(X, y, 7), X, y,
                      max_epochs=50, patience=50, task=Diverging())
    with pytest.raises(ValueError, match=r"training diverged at epoch \d+ .*: lower optim.lr") as err:
        trainer.fit()
    assert "\n" not in str(err.value) and trainer.epoch < 5  # stopped at once, not after 50 epochs
