"""The package's shape: imports flow one way through the layers, every config option composes,
and the public API is importable from the top."""

import ast
from pathlib import Path

import pytest

from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.resources import conf_dir

PKG = Path(__file__).resolve().parent.parent / "ur10fd"

#: Each layer may import only from layers of a lower rank (and its own); the entry points on top.
RANK = {"registry": 0, "_checks": 0, "resources": 0, "sim": 1, "learn": 2, "io": 3, "online": 4, "config": 5,
        "jobs": 6, "bench": 7, "train": 7, "evaluate": 7, "monitor": 7, "export": 7, "report": 7,
        "commission": 7}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("ur10fd"):
            names = [f"{node.module}.{a.name}" for a in node.names] if node.module == "ur10fd" else [node.module]
            out += [(node.lineno, n) for n in names]
        elif isinstance(node, ast.ImportFrom) and node.level:
            out.append((node.lineno, "<relative>"))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("ur10fd")]
    return out


def import_violations(pkg: Path = PKG) -> list[str]:
    bad = []
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(pkg.parent).with_suffix("")
        module = ".".join(rel.parts)
        layer = _layer(module)
        if layer in ("__init__", "__main__"):
            continue  # the top package re-exports the public API lazily
        for line, target in _imports(path):
            if target == "<relative>":
                bad.append(f"{module}:{line}: relative import (write ur10fd.<layer>.<module>)")
                continue
            tl = _layer(target)
            if tl == "__version__" or tl == "__init__":
                continue
            if tl not in RANK or layer not in RANK:
                bad.append(f"{module}:{line}: {target}: layer not in the table")
            elif RANK[tl] > RANK[layer]:
                bad.append(f"{module}:{line}: {layer} (rank {RANK[layer]}) imports {target} (rank {RANK[tl]})")
    return bad


def test_imports_flow_one_way():
    assert import_violations() == []


def test_the_import_check_can_fail(tmp_path):
    pkg = tmp_path / "ur10fd"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "sim" / "plant.py").write_text("from ur10fd.jobs.training import train\nfrom .faults import Fault\n")
    bad = import_violations(pkg)
    assert len(bad) == 2 and "sim (rank 1) imports ur10fd.jobs.training" in bad[0] and "relative import" in bad[1]


def test_public_api_from_the_top():
    import ur10fd
    from ur10fd import load_diagnoser, load_robot, seed_dataset

    assert load_robot().dof == 6 and callable(load_diagnoser) and callable(seed_dataset)
    assert set(ur10fd.__all__) >= {"load_robot", "load_diagnoser", "seed_dataset"}
    with pytest.raises(AttributeError):
        ur10fd.no_such_name  # noqa: B018


def _options(group: str) -> list[str]:
    return sorted(f.stem for f in (conf_dir() / group).glob("*.yaml"))


#: the study's path has 6 joints: a 7-dof arm needs a 7-joint motion
SEVEN = ["trajectory.start_deg=[0,10,0,-60,0,40,0]", "trajectory.end_deg=[30,-20,40,-90,30,60,45]"]
CASES = [(g, o) for g in ("robot", "trajectory", "fault", "measurement", "features", "task", "model", "optim")
         for o in _options(g)] + [("experiment", o) for o in _options("experiment")]


@pytest.mark.parametrize("group, option", CASES, ids=[f"{g}={o}" for g, o in CASES])
def test_every_option_composes_and_builds(group, option):
    extra = {("robot", "iiwa14"): SEVEN,
             ("trajectory", "file"): [f"trajectory.path={Path(__file__).parent / 'data' / 'motions' / 'study_path.csv'}"],
             ("fault", "multi"): ["task=fault_multilabel"],  # several faulty joints: not fault_class's classes
             **{("model", m): ["data.window=10"] for m in ("gru", "tcn", "window_mlp")},  # they train on windows
             }.get((group, option), [])
    cfg = compose_config("train", [f"{group}={option}", *extra])
    validate(cfg)  # builds every component of the composed config
    if group == "robot":
        assert cfg.robot.urdf == option
    elif group != "experiment":
        assert cfg[group].name == option  # the node names the implementation it is built from


@pytest.mark.parametrize("entry", ["evaluate", "monitor", "export"])
def test_every_entry_point_composes(entry):
    cfg = compose_config(entry, ["checkpoint=study"])
    assert cfg.checkpoint == "study"
    if entry != "export":
        assert cfg.robot.urdf == "ur10" and cfg.fault.offset_deg == cfg.fault_deg == 0.5


def test_an_options_unknown_field_is_refused():
    from hydra.errors import ConfigCompositionException

    with pytest.raises(ConfigCompositionException):
        compose_config("train", ["optim=adam", "optim.momentum=0.5"])
    with pytest.raises(ConfigCompositionException):
        compose_config("train", ["model=bpnn", "model.dropout=0.1"])  # only mlp has dropout
    assert compose_config("train", ["model=mlp", "model.dropout=0.1"]).model.dropout == 0.1
