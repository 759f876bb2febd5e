import json
from pathlib import Path

import pytest
import torch

from ur10fd.resources import conf_dir

torch.set_flush_denormal(True)

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def robot():
    from ur10fd.learn.data import default_robot

    return default_robot()


@pytest.fixture(scope="session")
def ur10():
    from ur10fd.sim.robot import load_robot

    return load_robot("ur10")


@pytest.fixture(scope="session")
def iiwa():
    from ur10fd.sim.robot import load_robot

    return load_robot("iiwa14")


@pytest.fixture(scope="session")
def exported_path():
    """The study's exported network, as shipped inside the package (``checkpoint=study``)."""
    from ur10fd.resources import shipped_model

    return shipped_model("study")


@pytest.fixture(scope="session")
def exported_json(exported_path):
    return json.loads(exported_path.read_text())


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory):
    """A 3-epoch, 50 Hz ur10fd checkpoint (float32 bpnn), shared by the test files of a session."""
    out = tmp_path_factory.getbasetemp() / "tiny_train"
    ckpt = out / "checkpoints" / "best.pt"
    if not ckpt.is_file():
        from hydra import compose, initialize_config_dir

        from ur10fd import jobs
        from ur10fd.config.schema import register_schema

        register_schema()
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = compose(config_name="train", overrides=["trainer.max_epochs=3", "trainer.figures=false",
                                                          "trainer.tensorboard=false", "freq=50",
                                                          "trainer.progress=none"])
        jobs.train(cfg, out)
    return ckpt


def pytest_collection_modifyitems(session, config, items):
    """Heaviest test files first (tests/weights.json, ``scripts/test_weights.py``), each file's tests
    in their own order: ``--dist loadfile`` hands the files out in this order, so the two workers of
    ``make test`` end together. A file not in the weights goes last; the order changes no result."""
    path = REPO / "tests" / "weights.json"
    try:
        weights = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    rank = {}
    for i, item in enumerate(items):
        name = item.nodeid.split("::", 1)[0]
        rank.setdefault(name, (-float(weights.get(name, 0.0)), i))
    items.sort(key=lambda it: rank[it.nodeid.split("::", 1)[0]])
