"""The on-the-fly generator's chunks: one plant call for many batches, aligned to epochs.

Exact resume between epochs (source and end to end), determinism, bounded chunks, the same
distribution as one call per batch (uniform classes and times, i.i.d.), every chunked sample
equal to the plant's float64 pipeline at its time and class, and nothing left running."""

from __future__ import annotations

import threading

import pytest
import torch
from hydra import compose, initialize_config_dir

from ur10fd import FaultSpec, jobs, make_trajectory, scenario_dataset
from ur10fd.config.schema import register_schema
from ur10fd.learn.data import (
    DEFAULT_CHUNK_SAMPLES,
    MAX_CHUNK_SAMPLES,
    OnTheFlyBatches,
    default_robot,
    epoch_chunks,
)
from ur10fd.learn.features import get_features
from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.resources import conf_dir
from ur10fd.sim.faults import inject, joint_mask
from ur10fd.sim.plant import Plant

register_schema()

# chi-square 0.999 quantiles (scipy.stats.chi2.ppf(0.999, df)): a false alarm once in a thousand
# seeds, and the seeds are fixed
CHI2_999 = {6: 22.458, 19: 43.820, 69: 111.055}


class RecordingPlant(Plant):
    """The plant, keeping every draw's size, times and classes."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.calls: list[tuple[int, torch.Tensor, torch.Tensor]] = []

    def draw(self, trajectory, n, generator, classes=None):
        s = super().draw(trajectory, n, generator, classes)
        self.calls.append((n, s.t_s, s.label))
        return s


@pytest.fixture(scope="module")
def scenario():
    traj, spec = make_trajectory("linear"), FaultSpec(offset_deg=0.5, amplitude_deg=0.2, disturbance_hz=3.0)
    scaler = MinMaxScaler().fit(scenario_dataset(traj, 50, spec).X)
    return default_robot(), traj, spec, scaler


def source(scenario, plant_cls=Plant, **kw):
    robot, traj, spec, scaler = scenario
    kw = {"batch_size": 256, "batches_per_epoch": 5, "seed": 3, **kw}
    return OnTheFlyBatches(plant_cls(robot, spec, pose_dtype=torch.float32), traj, scaler, **kw)


def epochs(src, n):
    return [list(src) for _ in range(n)]


def same(a, b):
    return len(a) == len(b) and all(
        len(ea) == len(eb) and all(torch.equal(xa, xb) and torch.equal(ya, yb) for (xa, ya), (xb, yb) in zip(ea, eb))
        for ea, eb in zip(a, b))


# ---- chunks ----------------------------------------------------------------------------------
@pytest.mark.parametrize("bpe, most, expected", [
    (20, 16, [10, 10]), (21, 16, [11, 10]), (20, 32, [20]), (16, 16, [16]), (17, 16, [9, 8]),
    (5, 1, [1, 1, 1, 1, 1]), (1, 64, [1]), (100, 32, [25, 25, 25, 25]), (7, 3, [3, 2, 2]),
])
def test_epoch_chunks_are_the_fewest_most_equal(bpe, most, expected):
    assert epoch_chunks(bpe, most) == expected


def test_epoch_chunks_invariants():
    for bpe in range(1, 80):
        for most in range(1, 40):
            c = epoch_chunks(bpe, most)
            assert sum(c) == bpe and max(c) <= most and max(c) - min(c) <= 1
            assert len(c) == -(-bpe // most)  # as few plant calls as the bound allows


def test_one_plant_call_per_chunk_sliced_into_batches(scenario):
    src = source(scenario, RecordingPlant, batch_size=128, batches_per_epoch=7, chunk_batches=3)
    batches = list(src)
    assert [n for n, _, _ in src.plant.calls] == [3 * 128, 2 * 128, 2 * 128]
    assert [b[0].shape for b in batches] == [(128, 6)] * 7
    assert all(X.dtype == torch.float32 and y.dtype == torch.int64 and X.is_contiguous() for X, y in batches)
    labels = torch.cat([y for _, y in batches])
    assert torch.equal(labels, torch.cat([y for _, _, y in src.plant.calls]))  # the chunks, in order, whole


def test_chunk_size_default_and_bound(scenario):
    assert source(scenario, batch_size=1024).chunk_batches == DEFAULT_CHUNK_SAMPLES // 1024 == 16
    assert source(scenario, batch_size=256).chunk_batches == 64
    assert source(scenario, batch_size=3000).chunk_batches == DEFAULT_CHUNK_SAMPLES // 3000
    assert source(scenario, batch_size=100_000).chunk_batches == 1  # a batch is a chunk; never less
    assert source(scenario, batch_size=1024, chunk_batches=32).chunk_batches == MAX_CHUNK_SAMPLES // 1024
    assert source(scenario, batch_size=100_000, chunk_batches=1).chunk_batches == 1
    with pytest.raises(ValueError, match=r"chunk_batches must be <= 32 at batch_size=1024"):
        source(scenario, batch_size=1024, chunk_batches=33)
    for bad in (0, -1, float("nan"), "x"):
        with pytest.raises(ValueError, match="chunk_batches must be"):
            source(scenario, chunk_batches=bad)


def test_draw_is_still_n_fresh_samples_from_one_plant_call(scenario):
    src = source(scenario, RecordingPlant)
    X, y = src.draw(37)
    assert X.shape == (37, 6) and y.shape == (37,) and [n for n, _, _ in src.plant.calls] == [37]


# ---- determinism and exact resume ------------------------------------------------------------
def test_same_seed_same_batches_and_epochs_fresh(scenario):
    a, b = epochs(source(scenario), 3), epochs(source(scenario), 3)
    assert same(a, b)
    assert not torch.equal(a[0][0][0], a[1][0][0]) and not torch.equal(a[0][0][0], a[0][1][0])
    assert not same(a, epochs(source(scenario, seed=4), 3))


@pytest.mark.parametrize("chunk", [1, 2, 5, None])
def test_state_between_epochs_resumes_exactly(scenario, chunk):
    whole = epochs(source(scenario, chunk_batches=chunk, batches_per_epoch=7), 4)
    first = source(scenario, chunk_batches=chunk, batches_per_epoch=7)
    head = epochs(first, 2)
    state = first.state_dict()
    assert set(state) == {"rng"}  # the checkpoint format is unchanged: between epochs, the RNG is all
    resumed = source(scenario, chunk_batches=chunk, batches_per_epoch=7, seed=99)  # its own seed is replaced
    resumed.load_state_dict(state)
    assert same(head + epochs(resumed, 2), whole)


def test_resumed_on_the_fly_training_is_bit_identical(tmp_path):
    common = ["freq=50", "trainer.progress=none", "data.source=on_the_fly", "data.batch_size=128",
              "data.batches_per_epoch=5", "trainer.patience=100", "trainer.figures=false",
              "trainer.tensorboard=false"]

    def cfg(overrides):
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            return compose("train", overrides=overrides)

    full = jobs.train(cfg(common + ["trainer.max_epochs=6"]), tmp_path / "full", common)
    half = jobs.train(cfg(common + ["trainer.max_epochs=2"]), tmp_path / "half", common)
    assert half["epochs_run"] == 2
    resume = [f"resume={tmp_path / 'half' / 'checkpoints' / 'last.pt'}", "trainer.max_epochs=6"]
    resumed = jobs.train(cfg(resume), tmp_path / "resumed", resume)  # the rest comes from the checkpoint
    assert resumed["epochs_run"] == full["epochs_run"] == 6
    for k in ("accuracy", "cross_entropy", "auroc"):
        assert resumed["test"][k] == full["test"][k], k
    a = torch.load(tmp_path / "full" / "checkpoints" / "last.pt", weights_only=True)
    b = torch.load(tmp_path / "resumed" / "checkpoints" / "last.pt", weights_only=True)
    for name, w in a["model"]["state"].items():
        assert torch.equal(w, b["model"]["state"][name]), name
    assert a["config"]["data"]["source"] == b["config"]["data"]["source"] == "on_the_fly"
    assert torch.equal(a["rng"]["source"]["rng"], b["rng"]["source"]["rng"])
    assert [h["train_loss"] for h in a["trainer"]["history"]] == [h["train_loss"] for h in b["trainer"]["history"]]


# ---- the same distribution -------------------------------------------------------------------
def chi2(counts: torch.Tensor) -> float:
    counts = counts.double()
    expected = counts.sum() / counts.numel()
    return float(((counts - expected) ** 2 / expected).sum())


@pytest.mark.parametrize("seed", [0, 1])
def test_classes_and_times_are_uniform_and_independent(scenario, seed):
    src = source(scenario, RecordingPlant, batch_size=512, batches_per_epoch=20, chunk_batches=8, seed=seed)
    labels = torch.cat([y for _ in range(2) for _, y in src])  # 2 epochs, 20 480 samples
    t = torch.cat([c[1] for c in src.plant.calls])
    assert torch.equal(labels, torch.cat([c[2] for c in src.plant.calls]))
    T = scenario[1].duration_s
    assert float(t.min()) >= 0 and float(t.max()) <= T
    tbin = (t / T * 10).long().clamp(max=9)
    assert chi2(torch.bincount(labels, minlength=7)) < CHI2_999[6]
    assert chi2(torch.bincount((t / T * 20).long().clamp(max=19), minlength=20)) < CHI2_999[19]
    assert chi2(torch.bincount(labels * 10 + tbin, minlength=70)) < CHI2_999[69]  # class x time: independent
    # every batch position of a chunk sees the same classes (no order inside a chunk): the first
    # and last batch of each chunk, pooled, against uniform
    per_batch = labels.view(-1, 512)
    for pos in (0, 7):
        assert chi2(torch.bincount(per_batch[pos::8].flatten(), minlength=7)) < CHI2_999[6]


def test_chunked_samples_equal_the_float64_pipeline(scenario):
    """Every sample of every batch of a chunked epoch is the data-set pipeline, by hand in float64,
    at its drawn time and class, to float32's precision."""
    robot, traj, spec, scaler = scenario
    src = source(scenario, RecordingPlant, batch_size=64, batches_per_epoch=6, chunk_batches=4)
    batches = list(src)
    U = torch.cat([X for X, _ in batches])
    y = torch.cat([y for _, y in batches])
    t = torch.cat([c[1] for c in src.plant.calls])
    assert torch.equal(y, torch.cat([c[2] for c in src.plant.calls])) and len(t) == 6 * 64
    mask = torch.stack([joint_mask(int(c), 6) for c in y])
    X64 = get_features("pose_rpy")(robot.fk(inject(traj.q_rad(t), t, mask, spec)))
    assert (U.double() - scaler(X64)).abs().max() < 1e-4


# ---- nothing left running --------------------------------------------------------------------
def test_abandoned_or_failing_epochs_leave_nothing_running(scenario):
    before = threading.active_count()
    src = source(scenario, batches_per_epoch=6, chunk_batches=3)
    it = iter(src)
    next(it)
    del it  # the trainer stopped early: an epoch left half-read
    with pytest.raises(RuntimeError, match="the trainer raised"):
        for _ in src:
            raise RuntimeError("the trainer raised")
    assert len(list(src)) == 6  # the source still serves whole epochs
    assert threading.active_count() == before
