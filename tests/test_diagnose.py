"""Diagnoser.diagnose (commanded joints and measured poses in, posteriors out), the minmax and zscore scalers, residual features end to end.

Training through the entry (features=residual scaler=zscore model=mlp), reload, the scaler's
fit, round trips and checkpoint checks, the monitor's fast path, export."""

import copy
import math

import numpy as np
import pytest
import torch

from ur10fd import jobs
from ur10fd.config.build import build_scenario
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.io import checkpoint
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.learn.data import OnTheFlyBatches, fit_draw, plant_dataset, stratified_split
from ur10fd.learn.normalisation import MinMaxScaler, ZScoreScaler, scaler_from_state
from ur10fd.online import DecisionLogic, SampleDiagnoser, ScenarioSource, run_stream
from ur10fd.sim.faults import Offset, joint_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

QUICK = ["freq=50", "trainer.max_epochs=3", "trainer.progress=none", "trainer.figures=false",
         "trainer.tensorboard=false", "data.batch_size=128"]
RESIDUAL = ["features=residual", "scaler=zscore", "model=mlp"]


def train(out, overrides):
    return jobs.train(compose_config("train", overrides), out, overrides)


@pytest.fixture(scope="module")
def residual_run(tmp_path_factory):
    """features=residual scaler=zscore model=mlp (18-128-128-128-7), through the training entry."""
    out = tmp_path_factory.mktemp("residual") / "run"
    ov = QUICK + RESIDUAL
    return train(out, ov), out, ov


@pytest.fixture(scope="module")
def residual_ckpt(residual_run):
    return residual_run[1] / "checkpoints" / "best.pt"


def motion(robot, joints=3, hz=50.0, offset=0.5):
    """A faulted motion's commanded joints and measured poses (float64) from the plant."""
    mask = joint_mask(joints, robot.dof)[None]
    s = Plant(robot, Offset(offset)).along(make_trajectory("linear"), hz, mask, torch.Generator().manual_seed(0))
    return s.q_cmd_rad, s.pose


def batched(d, q, pose):
    """The batched path by hand: the feature kind, the diagnoser's logits, its posterior calibration
    (a trained checkpoint's temperature; the study's network: none), softmax in float64."""
    X = d.features.compute(q, pose, d.robot if d.features.needs_nominal else None)
    return torch.softmax(d.calibrated(d.logits(X).double()), -1)


# ---- training, reload ---------------------------------------------------------------------------
def test_a_residual_zscore_mlp_run_trains_and_reloads(residual_run, residual_ckpt):
    result, out, ov = residual_run
    assert result["status"] == "completed" and result["epochs_run"] == 3
    assert result["feature_names"][:6] == ["dx_mm", "dy_mm", "dz_mm", "rx_deg", "ry_deg", "rz_deg"]
    assert len(result["feature_names"]) == 18 and result["config"]["scaler"] == {"name": "zscore", "eps": 1e-6,
                                                                                  "clip": None}
    ckpt = checkpoint.load(residual_ckpt)
    assert ckpt["scaler"]["kind"] == "zscore" and ckpt["model"]["in_features"] == 18
    d = load_diagnoser(residual_ckpt)
    assert isinstance(d.scaler, ZScoreScaler) and d.dof == d.robot_dof == 6 and d.robot.name == "ur10"
    assert [m.out_features for m in d.model.net if isinstance(m, torch.nn.Linear)] == [128, 128, 128, 7]
    # fitted on the train split only
    cfg = compose_config("train", ov)
    sc = build_scenario(cfg)
    ds = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, "residual", seed=cfg.seed)
    tr, _, _ = stratified_split(ds.y, cfg.data.train_fraction, cfg.data.val_fraction, seed=cfg.seed)
    assert torch.equal(d.scaler.mean, ds.X[tr].mean(0))
    assert torch.equal(d.scaler.std, ds.X[tr].std(0, correction=0).clamp_min(1e-6))
    assert not torch.equal(d.scaler.mean, ds.X.mean(0))


def test_minmax_default_is_the_studys_scaler(tiny_checkpoint):
    ckpt = checkpoint.load(tiny_checkpoint)
    assert ckpt["config"]["scaler"] == {"name": "minmax", "eps": 1e-9, "clip": True}
    d = load_diagnoser(tiny_checkpoint)
    assert type(d.scaler) is MinMaxScaler and d.scaler.clip and d.scaler.eps == 1e-9


# ---- diagnose -------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["residual", "pose"])
def test_diagnose_equals_the_batched_logits_path(which, residual_ckpt, tiny_checkpoint):
    d = load_diagnoser(residual_ckpt if which == "residual" else tiny_checkpoint)
    q, pose = motion(d.robot, 4)
    ref = batched(d, q, pose)
    got = d.diagnose(q, pose)
    assert got.dtype == torch.float64 and got.shape == (q.shape[0], 7)
    assert torch.equal(got, ref)
    assert torch.equal(d.diagnose(q.numpy(), pose.numpy()), ref)  # numpy in, the same
    assert torch.equal(d.diagnose(q, pose, t_s=np.arange(q.shape[0]) / 50.0), ref)
    f32 = d.diagnose(q.float(), pose.float().numpy())  # float32 in: rounded inputs, close posteriors
    assert float((f32 - ref).abs().max()) < 1e-2 and bool((f32.argmax(1) == ref.argmax(1)).float().mean() > 0.95)
    if which == "residual":
        assert float((ref.argmax(1) == 4).double().mean()) > 0.9  # a joint-4 fault, seen through the residual


def test_diagnose_the_study_model_by_name(robot):
    d = load_diagnoser("study")
    assert d.kind == "exported" and d.dof == 6 and d.robot.name == "ur10" and d.feature == "pose_rpy"
    q, pose = motion(d.robot, 3, hz=200.0)
    post = d.diagnose(q, pose)
    assert torch.equal(post, batched(d, q, pose))
    assert bool((post.argmax(1) == 3).all())  # Fig. 8: joint 3 throughout
    assert abs(float(post[:, 3].mean()) - 0.89) <= 0.01


@pytest.mark.parametrize("args, match", [
    (lambda q, p: (q[:, :5], p), r"q_cmd_rad must have shape \(N, 6\) for this 6-joint model, got \(10, 5\)"),
    (lambda q, p: (q, p[:, :3]), r"pose must have shape \(N, 4, 4\), got \(10, 3, 4\)"),
    (lambda q, p: (q, p[:9]), "pose has 9 samples but q_cmd_rad 10"),
    (lambda q, p: (q.to(torch.int64), p), "q_cmd_rad must be float32 or float64, got a torch tensor of torch.int64"),
    (lambda q, p: (q.numpy().astype(np.int32), p), "q_cmd_rad must be float32 or float64, got a numpy array of int32"),
    (lambda q, p: (q.tolist(), p), "q_cmd_rad must be a numpy array or a torch tensor"),
    (lambda q, p: (q, p.numpy().astype(np.float16)), "pose must be float32 or float64"),
    (lambda q, p: (torch.where(torch.arange(10)[:, None] == 4, math.nan, q), p),
     r"q_cmd_rad has 6 non-finite values \(first in row 4\)"),
    (lambda q, p: (q, torch.where(torch.arange(10)[:, None, None] == 2, math.inf, p)), "pose has 16 non-finite values"),
    (lambda q, p: (q, p * 1000), r"pose\[0\] is not a homogeneous transform: its bottom row"),
    (lambda q, p: (q, torch.cat((p[:, :3] * 2, p[:, 3:]), 1)), r"pose\[0\] is not a rigid transform"),
    (lambda q, p: (q, p, np.zeros(9)), r"t_s must have shape \(10,\)"),
    (lambda q, p: (q, p, np.full(10, np.nan)), "t_s has 10 non-finite values"),
])
def test_diagnose_refuses_bad_input_in_one_line(residual_ckpt, args, match):
    d = load_diagnoser(residual_ckpt)
    q, pose = motion(d.robot)
    with pytest.raises(ValueError, match=match) as err:
        d.diagnose(*args(q[:10], pose[:10]))
    assert "\n" not in str(err.value)


def test_diagnose_an_empty_motion_and_a_robot_of_another_size(residual_ckpt):
    d = load_diagnoser(residual_ckpt)
    assert d.diagnose(np.zeros((0, 6)), np.zeros((0, 4, 4))).shape == (0, 7)
    from ur10fd.sim.robot import load_robot

    with pytest.raises(ValueError, match="robot 'iiwa14' has 7 joints but the model diagnoses 6"):
        d.robot = load_robot("iiwa14")


# ---- the monitor's per-sample path ------------------------------------------------------------
def test_sample_diagnoser_serves_residual_features(residual_ckpt):
    d = load_diagnoser(residual_ckpt)
    fast = SampleDiagnoser(d)  # constructed = self-checked against the batched path
    assert fast.fast and fast.computes_nominal and fast.n_features == 18
    src = ScenarioSource(Plant(d.robot, Offset(0.5, onset_s=1.0)), make_trajectory("linear"), 50.0, 2)
    tr = run_stream(src, fast, DecisionLogic(fast.n_classes))
    assert src.needs_nominal is False  # the fast path computes the nominal pose itself
    ref = d.diagnose(src._q_cmd, src._pose).numpy()
    np.testing.assert_allclose(tr.posteriors, ref, rtol=0, atol=1e-5)  # float32 network
    assert tr.feature_names == d.feature_names
    slow = SampleDiagnoser(d, fast=False)
    tr2 = run_stream(ScenarioSource(Plant(d.robot, Offset(0.5, onset_s=1.0)), make_trajectory("linear"), 50.0, 2),
                     slow, DecisionLogic(slow.n_classes))
    np.testing.assert_allclose(tr2.posteriors, ref, rtol=0, atol=1e-6)
    # one call with the nominal pose given, one without: the same
    k = 17
    p1 = fast(src._pose[k], src.kin(src._q_cmd[k]).copy(), src._q_cmd[k])[0].copy()
    p2 = fast(src._pose[k], None, src._q_cmd[k])[0].copy()
    np.testing.assert_allclose(p1, p2, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="needs the commanded joints q_cmd"):
        fast(src._pose[k])


def test_the_fast_path_serves_residual_polar(tmp_path):
    out = tmp_path / "run"
    ov = QUICK + ["features=residual_polar", "scaler=zscore", "model=mlp"]
    train(out, ov)
    d = load_diagnoser(out / "checkpoints" / "best.pt")
    fast = SampleDiagnoser(d)  # self-checked against the batched path at construction
    assert fast.fast and fast.n_features == 26 and d.feature == "residual_polar"
    src = ScenarioSource(Plant(d.robot, Offset(0.5, onset_s=1.0)), make_trajectory("linear"), 50.0, 5)
    tr = run_stream(src, fast, DecisionLogic(fast.n_classes))
    np.testing.assert_allclose(tr.posteriors, d.diagnose(src._q_cmd, src._pose).numpy(), rtol=0, atol=1e-5)


def test_the_fast_residual_path_is_checked_off_the_nominal_pose(residual_ckpt, monkeypatch):
    """The construction-time check sees a wrong residual (here: the rotation's sign flipped)."""
    import ur10fd.online.sample as sample

    d = load_diagnoser(residual_ckpt)
    original = sample.SampleDiagnoser._residual

    def wrong(self, pose, nominal, q_cmd):
        f = original(self, pose, nominal, q_cmd)
        return f[:3] + [-v for v in f[3:6]] + f[6:]

    monkeypatch.setattr(sample.SampleDiagnoser, "_residual", wrong)
    with pytest.raises(RuntimeError, match="per-sample diagnosis differs from the batched stages"):
        SampleDiagnoser(d)


@pytest.mark.parametrize("scaler", ["zscore_clip", "minmax"])
def test_the_fast_residual_path_serves_every_scaler(residual_ckpt, scaler):
    d = copy.copy(load_diagnoser(residual_ckpt))
    q, pose = motion(d.robot, 5)
    X = d.features.compute(q, pose, d.robot)
    d.scaler = ZScoreScaler(d.scaler.mean, d.scaler.std, clip=0.5) if scaler == "zscore_clip" else MinMaxScaler().fit(X[::3])
    fast, slow = SampleDiagnoser(d), SampleDiagnoser(d, fast=False)  # the fast one self-checked at construction
    assert fast.fast and not slow.fast
    for k in (0, 40, 200):
        a, fa, ua = (x.copy() for x in fast(pose[k].numpy(), None, q[k].numpy()))
        b, fb, ub = slow(pose[k].numpy(), None, q[k].numpy())
        np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ua, ub, rtol=0, atol=1e-9)
        # float32 logits' rounding, magnified by the posterior calibration's gain (a temperature T: 1 / T)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5 * max(1.0, d.calibration.gain))
    if scaler == "zscore_clip":
        assert float(np.abs(ua).max()) <= 0.5


# ---- scalers ----------------------------------------------------------------------------------------
def test_scaler_round_trips_and_kinds():
    g = torch.Generator().manual_seed(0)
    X = torch.randn(200, 5, generator=g, dtype=torch.float64) * torch.tensor([1.0, 10, 0.1, 3, 0], dtype=torch.float64)
    Y = torch.randn(50, 5, generator=g, dtype=torch.float64) * 20
    for sc in (MinMaxScaler(feature_names="abcde").fit(X), ZScoreScaler().fit(X), ZScoreScaler(clip=3.0).fit(X),
               MinMaxScaler(clip=False).fit(X)):
        state = sc.state_dict()
        assert state["kind"] == sc.kind
        back = scaler_from_state(state)
        assert type(back) is type(sc) and torch.equal(back(Y), sc(Y)) and back(Y).dtype == Y.dtype
        assert torch.equal(back(Y.float()), sc(Y.float()))
    z = ZScoreScaler().fit(X)
    torch.testing.assert_close(z.mean, X.mean(0), rtol=0, atol=0)
    assert float(z.std[4]) == 1e-6 and torch.equal(z(X)[:, 4], torch.zeros(200, dtype=torch.float64))  # constant: eps
    U = z(X)
    torch.testing.assert_close(U[:, :4].mean(0), torch.zeros(4, dtype=torch.float64), rtol=0, atol=1e-12)
    torch.testing.assert_close(U[:, :4].std(0, correction=0), torch.ones(4, dtype=torch.float64), rtol=0, atol=1e-12)
    assert float(ZScoreScaler(clip=2.0).fit(X)(Y).abs().max()) == 2.0 and float(z(Y).abs().max()) > 2.0
    # the study's min-max, bit for bit
    m = MinMaxScaler().fit(X)
    assert torch.equal(m(Y), ((Y - X.min(0).values) / (X.max(0).values - X.min(0).values).clamp_min(1e-9)).clamp(0, 1))
    legacy = {k: v for k, v in m.state_dict().items() if k != "kind"}  # a checkpoint from before the kinds
    assert type(scaler_from_state(legacy)) is MinMaxScaler and torch.equal(scaler_from_state(legacy)(Y), m(Y))


@pytest.mark.parametrize("make, match", [
    (lambda: scaler_from_state({"kind": "robust", "x": 1}), "scaler kind 'robust' is not allowed: must be one of minmax, zscore"),
    (lambda: scaler_from_state({"kind": "zscore", "mean": torch.zeros(3)}), "scaler state is missing 'std'"),
    (lambda: ZScoreScaler(torch.zeros(3), torch.zeros(3)), "std must be > 0"),
    (lambda: ZScoreScaler(clip=-1.0), "clip must be null"),
    (lambda: ZScoreScaler(eps=0.0), "eps must be a finite number > 0"),
    (lambda: ZScoreScaler()(torch.zeros(2, 3)), "scaler is not fitted"),
    (lambda: ZScoreScaler().fit(torch.zeros(4, 3))(torch.zeros(2, 5)), "scaler expects 3 features, got 5"),
    (lambda: ZScoreScaler().fit(torch.zeros(0, 3)), "non-empty"),
])
def test_scaler_refusals_are_one_line(make, match):
    with pytest.raises(ValueError, match=match) as err:
        make()
    assert "\n" not in str(err.value)


def test_scaler_config_group():
    assert compose_config("train").scaler.name == "minmax"
    cfg = compose_config("train", ["scaler=zscore", "scaler.clip=4"])
    assert cfg.scaler.clip == 4.0 and cfg.scaler.eps == 1e-6
    validate(cfg)
    with pytest.raises(ValueError, match=r"^scaler.clip must be null \(no clipping\) or a finite number > 0, got -1.0$"):
        validate(compose_config("train", ["scaler=zscore", "scaler.clip=-1"]))
    with pytest.raises(ValueError, match="scaler.eps must be a finite number > 0"):
        validate(compose_config("train", ["scaler.eps=0"]))
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException):
        compose_config("train", ["scaler=robust"])


# ---- checkpoint checks per kind -----------------------------------------------------------------------
def edited(src, dst, edit):
    ckpt = torch.load(src, weights_only=True)
    edit(ckpt)
    ckpt.pop("digest", None)
    checkpoint.save_atomic(ckpt, dst)  # a fresh digest: the edit reaches the checks
    return dst


@pytest.mark.parametrize("edit, match", [
    (lambda c: c["scaler"].update(std=torch.zeros_like(c["scaler"]["std"])), r"scaler std <= 0 for feature\(s\) \[0, 1"),
    (lambda c: c["scaler"]["std"].__setitem__(3, -1.0), r"scaler std <= 0 for feature\(s\) \[3\]"),
    (lambda c: c["scaler"]["mean"].__setitem__(2, math.nan), "scaler mean has 1 non-finite values"),
    (lambda c: c["scaler"]["std"].__setitem__(2, math.inf), "scaler std has 1 non-finite values"),
    (lambda c: c["scaler"].update(mean=c["scaler"]["mean"][:5]), r"scaler mean has shape \(5,\); the model has 18 features"),
    (lambda c: c["scaler"].pop("std"), "a zscore scaler must hold mean and std"),
    (lambda c: c["scaler"].update(kind="robust"), "scaler kind 'robust' is not allowed: must be one of minmax, zscore"),
    (lambda c: c["scaler"].update(clip=-2.0), "scaler clip"),
    (lambda c: c["scaler"].update(eps=math.nan), "scaler eps must be a finite number > 0"),
    (lambda c: c["scaler"].update(kind="minmax"), "scaler must hold xmin and xmax"),
    (lambda c: c["config"].update(features={"name": "pose_rpy"}), "features=pose_rpy has 6 values but the model takes 18"),
    (lambda c: c.update(robot=dict(c["robot"], dof=7)),
     "features=residual has 20 values for 7 joints but the model takes 18"),
])
def test_a_broken_zscore_checkpoint_is_refused_in_one_line(residual_ckpt, tmp_path, edit, match):
    bad = edited(residual_ckpt, tmp_path / "bad.pt", edit)
    with pytest.raises(ValueError, match=match) as err:
        checkpoint.load(bad)
    assert "\n" not in str(err.value) and str(bad) in str(err.value)


def test_a_checkpoint_from_before_the_scaler_group_loads_and_resumes(tiny_checkpoint, tmp_path):
    last = tiny_checkpoint.parent / "last.pt"

    def old(c):
        del c["scaler"]["kind"]
        for key in ("config", "config_unresolved"):
            c[key].pop("scaler", None)
    path = edited(last, tmp_path / "old" / "last.pt", old)
    d = load_diagnoser(path, "last")
    assert type(d.scaler) is MinMaxScaler
    resume = [f"resume={path}", "trainer.max_epochs=4"]
    r = train(tmp_path / "resumed", resume)
    assert r["epochs_run"] == 4 and r["config"]["scaler"] == {"name": "minmax", "eps": 1e-9, "clip": True}


# ---- zscore on fresh motions: fitted on a draw of them, exact resume ---------------------------------------
FRESH = ["trajectory=random", "trajectory.n_waypoints=3", "data.source=on_the_fly", "data.fresh_motions=true",
         "freq=20", "data.batches_per_epoch=2", "data.batch_size=128", "trainer.progress=none",
         "trainer.figures=false", "trainer.tensorboard=false", "trainer.patience=100"] + RESIDUAL


def test_zscore_on_fresh_motions_is_fitted_on_a_draw_of_them(tmp_path):
    cfg = compose_config("train", FRESH)
    sc = build_scenario(cfg)
    X = fit_draw(sc.plant(torch.float32), sc.trajectory, "residual", seed=cfg.seed + 2, fresh_motions=True)
    assert X.shape == (32768, 18) and torch.equal(X, fit_draw(sc.plant(torch.float32), sc.trajectory, "residual",
                                                               seed=cfg.seed + 2, fresh_motions=True))
    one = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, "residual").X
    # the configured motion alone understates the spread of some joint terms over fresh motions (a
    # scaler fitted on it would put fresh samples of those many of its standard deviations out)
    assert float((X[:, 6:].std(0) / one[:, 6:].std(0)).max()) > 3
    full = train(tmp_path / "full", FRESH + ["trainer.max_epochs=4"])
    half = train(tmp_path / "half", FRESH + ["trainer.max_epochs=2"])
    d = load_diagnoser(tmp_path / "full" / "checkpoints" / "last.pt", "last")
    torch.testing.assert_close(d.scaler.mean, X.mean(0), rtol=0, atol=0)
    assert half["epochs_run"] == 2
    resume = [f"resume={tmp_path / 'half' / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=4"]
    resumed = train(tmp_path / "resumed", resume)
    assert resumed["test"]["cross_entropy"] == full["test"]["cross_entropy"]
    a = torch.load(tmp_path / "full" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    assert all(torch.equal(w, b["model"]["state"][k]) for k, w in a["model"]["state"].items())
    assert torch.equal(a["scaler"]["std"], b["scaler"]["std"])


def test_fit_draw_leaves_the_sources_generator_alone(robot):
    traj = make_trajectory("random", robot=robot, seed=0, n_waypoints=3)
    plant = Plant(robot, Offset(0.5), pose_dtype=torch.float32)
    scaler = ZScoreScaler().fit(fit_draw(plant, traj, "residual", seed=5, fresh_motions=True, n=2048))
    a = OnTheFlyBatches(plant, traj, scaler, "residual", batch_size=64, batches_per_epoch=2, seed=3, fresh_motions=True)
    first = list(a)
    fit_draw(plant, traj, "residual", seed=5, fresh_motions=True, n=2048)
    b = OnTheFlyBatches(plant, traj, scaler, "residual", batch_size=64, batches_per_epoch=2, seed=3, fresh_motions=True)
    assert a.n_features == 18 and all(torch.equal(x[0], y[0]) for x, y in zip(first, list(b)))


# ---- export ---------------------------------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_a_zscore_model_exports_and_reproduces(residual_ckpt, tmp_path):
    from ur10fd.jobs.exporting import export

    info = export(residual_ckpt, tmp_path / "x")
    assert info["scaler"]["kind"] == "zscore" and len(info["scaler"]["mean"]) == 18
    assert info["check"]["onnx_posteriors"] <= info["check"]["tolerance"]
    d = load_diagnoser(residual_ckpt)
    q, pose = motion(d.robot)
    X = d.features.compute(q, pose, d.robot)
    ts = torch.jit.load(str(tmp_path / "x" / "diagnoser.torchscript.pt"))
    logits, _ = ts(X)
    torch.testing.assert_close(logits, d.logits(X), rtol=0, atol=1e-5)


def test_a_clipped_zscore_scaler_exports_its_clip(residual_ckpt, tmp_path):
    from ur10fd.io.export import DeployedDiagnoser

    d = load_diagnoser(residual_ckpt)
    d = copy.copy(d)
    d.scaler = ZScoreScaler(d.scaler.mean, d.scaler.std, clip=0.5)
    X = d.scaler.mean[None] + d.scaler.std[None] * torch.linspace(-5, 5, 11, dtype=torch.float64)[:, None]
    logits, _ = DeployedDiagnoser(d)(X)
    torch.testing.assert_close(logits, d.logits(X), rtol=0, atol=0)


def test_the_monitor_and_evaluate_jobs_serve_a_residual_checkpoint(residual_ckpt, tmp_path):
    s = jobs.run_monitor(compose_config("monitor", [f"checkpoint={residual_ckpt}", "features=residual", "freq=50",
                                                    "joint=3", "scopes=false"]), tmp_path / "mon")
    assert s["fast_path"] is True and s["diagnosis_failures"] == 0 and s["accuracy_predicted"] > 0.9
    e = jobs.evaluate(compose_config("evaluate", [f"checkpoint={residual_ckpt}", "figures=false"]), tmp_path / "ev", [])
    assert e["scenario"]["features"] == "residual" and e["metrics"]["accuracy"] > 0.9
