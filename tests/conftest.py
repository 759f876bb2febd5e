import json
from pathlib import Path

import pytest
import torch

torch.set_flush_denormal(True)

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
EXPORTED = SHARED / "reference" / "seed_bpnn_200hz_0p5deg.json"


@pytest.fixture(scope="session")
def robot():
    from ur10fd.data import default_robot

    return default_robot()


@pytest.fixture(scope="session")
def exported_path():
    if not EXPORTED.is_file():
        pytest.fail(f"reference network missing at {EXPORTED}: ../shared must sit beside the repository")
    return EXPORTED


@pytest.fixture(scope="session")
def exported_json(exported_path):
    return json.loads(exported_path.read_text())
