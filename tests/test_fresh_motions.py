"""On-the-fly training on fresh random motions: a new motion per chunk from a seed stream disjoint
from the configured (validation / test) motion's, deterministic, with an exact resume."""

import pytest
import torch

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.learn.data import OnTheFlyBatches, plant_dataset
from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.sim.faults import Offset
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory


def _source(robot, seed=3, fresh=True, traj=None):
    traj = traj or make_trajectory("random", robot=robot, seed=0, n_waypoints=3)
    plant = Plant(robot, Offset(0.5), pose_dtype=torch.float32)
    scaler = MinMaxScaler().fit(plant_dataset(Plant(robot, Offset(0.5)), traj, 20).X)
    return OnTheFlyBatches(plant, traj, scaler, batch_size=64, batches_per_epoch=4, seed=seed, chunk_batches=2,
                           fresh_motions=fresh)


def test_each_chunk_is_a_new_motion_from_a_disjoint_seed_stream(robot):
    src = _source(robot)
    seeds = [src.next_motion().seed for _ in range(20)]
    assert len(set(seeds)) == 20 and min(seeds) >= 2 ** 32  # never a configured (held-out) seed
    fresh, same = list(_source(robot)), list(_source(robot, fresh=False))
    assert not torch.equal(fresh[0][0], same[0][0])  # other motions than the configured one
    assert all(torch.equal(a[0], b[0]) for a, b in zip(fresh, list(_source(robot))))  # deterministic


def test_resume_between_epochs_is_exact(robot):
    src = _source(robot)
    list(src)
    state = src.state_dict()
    second = list(src)
    src2 = _source(robot)
    src2.load_state_dict(state)
    assert all(torch.equal(a[0], b[0]) and torch.equal(a[1], b[1]) for a, b in zip(second, list(src2)))


def test_fresh_motions_need_a_motion_family(robot):
    with pytest.raises(ValueError, match="needs a trajectory kind that makes new motions"):
        _source(robot, traj=make_trajectory("linear"))
    with pytest.raises(ValueError, match="data.fresh_motions=true is not allowed here"):
        validate(compose_config("train", ["data.fresh_motions=true"]))


def test_training_on_fresh_random_motions_runs(tmp_path):
    ov = ["trajectory=random", "trajectory.n_waypoints=3", "data.source=on_the_fly", "data.fresh_motions=true",
          "freq=20", "data.batches_per_epoch=2", "data.batch_size=128", "trainer.max_epochs=2", "trainer.progress=none",
          "trainer.figures=false", "trainer.tensorboard=false"]
    r = jobs.train(compose_config("train", ov), tmp_path / "r", ov)
    assert r["epochs_run"] == 2 and r["config"]["data"]["fresh_motions"] is True
