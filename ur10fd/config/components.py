"""One config group per component, each option a registered implementation.

A group (``robot/``, ``trajectory/``, ``fault/``, ``measurement/``, ``features/``, ``task/``,
``model/``, ``optim/``, ``scaler/``) maps a YAML option to an implementation registered under the
same name. Each option's structured schema (``<option>_schema`` in Hydra's ConfigStore) is
generated from the implementation's own signature, so its fields and defaults have one home, the
code, and an unknown field is an error at composition; the option's YAML only says what differs. A node's
``name`` is the registry key it is built from (``_target_``-style, but only registered names can
be instantiated, never an arbitrary import path from a config file).

Allowed values live with the implementation too: its constructor refuses a bad value with a
one-line ``ValueError`` naming the field, which :func:`build` prefixes with the group
(``trajectory.duration_s must be > 0, got -1``).
"""

from __future__ import annotations

import collections.abc
import dataclasses
import importlib
import inspect
import typing
from dataclasses import dataclass, field
from typing import Any, List, Optional

from omegaconf import DictConfig, OmegaConf


@dataclass(frozen=True)
class Group:
    """A config group: where its registry lives, which constructor parameters are filled at run
    time (not config fields), and fields every option shares (``common``: a dataclass)."""

    module: str
    registry: str
    runtime: tuple[str, ...] = ()
    common: Optional[type] = None

    def items(self):
        return getattr(importlib.import_module(self.module), self.registry)


@dataclass
class OptimProtocol:
    """Fields of every ``optim/`` option that belong to the training protocol, not to the update
    rule: how batches are formed, the learning-rate schedule, the loss normalisation."""

    full_batch: bool = False  # MATLAB trainers use the whole train split every epoch
    schedule: str = "none"  # none | cosine (anneal lr to lr * min_lr_ratio over trainer.max_epochs)
    min_lr_ratio: float = 0.01
    perf: str = "sample"  # loss normalisation: sample (mean over samples) | element (MATLAB: / classes too)


@dataclass
class RobotNode:
    """``robot/``: a shipped robot's name or a URDF file, the chain's end links, and a UR arm's own
    calibration file (its joint origins replace the model's: ``ur10fd.sim.calibration``)."""

    urdf: str = "ur10"  # ur10 | ur5 | ur3 | iiwa14 | ur3e | ur5e | ur10e | ur16e | ur20 | ur30 (shipped) or a path to a URDF file
    root_link: Optional[str] = None  # null: the URDF's root link
    tip_link: Optional[str] = None  # null: the URDF's only leaf link
    calibration: Optional[str] = None  # null: the nominal model; a UR arm's kinematics: YAML (ur_calibration's) for a shipped UR urdf


GROUPS: dict[str, Group] = {
    "trajectory": Group("ur10fd.sim.trajectory", "TRAJECTORIES", runtime=("robot",)),  # a motion may need the arm's limits
    "fault": Group("ur10fd.sim.faults", "FAULT_KINDS"),
    "measurement": Group("ur10fd.sim.measurement", "MEASUREMENTS"),
    "features": Group("ur10fd.learn.features", "FEATURES"),
    "task": Group("ur10fd.learn.tasks", "TASKS"),
    "model": Group("ur10fd.learn.models", "MODELS", runtime=("in_features", "n_classes")),
    "optim": Group("ur10fd.learn.optim", "OPTIMIZERS", runtime=("params",), common=OptimProtocol),
    # the fitted values are the training data's, never a config's
    "scaler": Group("ur10fd.learn.normalisation", "SCALERS", runtime=("xmin", "xmax", "mean", "std", "feature_names")),
}

#: The scenario's groups (shared by train, evaluate and monitor); the rest are the learner's.
SCENARIO_GROUPS = ("robot", "trajectory", "fault", "measurement", "features")


# --------------------------------------------------------------------------------------------
# Schemas from signatures
# --------------------------------------------------------------------------------------------
def _config_type(tp: Any) -> Any:
    """A Python annotation as a type OmegaConf can enforce (sequences become lists)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp in (int, float, bool, str):
        return tp
    if origin is typing.Union and type(None) in args:
        inner = [a for a in args if a is not type(None)]
        return Optional[_config_type(inner[0])] if len(inner) == 1 else Any
    if origin in (list, tuple, collections.abc.Sequence):
        elem = [a for a in args if a is not Ellipsis]
        return List[_config_type(elem[0])] if len(elem) == 1 and elem[0] in (int, float, bool, str) else List[Any]
    return Any


def _default(value: Any):
    if isinstance(value, (list, tuple)):
        return field(default_factory=lambda v=list(value): list(v))
    return value


def _fields_of(impl: Any, skip: tuple[str, ...]) -> list[tuple]:
    target = impl if callable(impl) else None
    if target is None or not (inspect.isfunction(target) or inspect.isclass(target)):
        return []  # an instance (a feature kind, a task): nothing to configure
    hints = typing.get_type_hints(target.__init__ if inspect.isclass(target) else target)
    out = []
    for p in inspect.signature(target).parameters.values():
        if p.name in skip or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name == "self":
            continue
        if p.default is p.empty:
            raise TypeError(f"{target.__qualname__}: parameter {p.name!r} needs a default to be a config field")
        out.append((p.name, _config_type(hints.get(p.name, Any)), _default(p.default)))
    return out


def component_schema(group: str, name: str) -> type:
    """The structured schema of option ``name`` of ``group``: ``name`` plus the implementation's
    parameters with their defaults (plus the group's common fields)."""
    g = GROUPS[group]
    impl = g.items().get(name)
    fields = [("name", str, name)] + _fields_of(impl, g.runtime)
    if g.common is not None:
        fields += [(f.name, f.type, f.default) for f in dataclasses.fields(g.common)]
    return dataclasses.make_dataclass(f"{group}_{name}_schema", fields)


def register_components() -> None:
    """Store every option's schema in Hydra's ConfigStore as ``<group>/<option>_schema``."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(group="robot", name="robot_schema", node=RobotNode)
    for group, g in GROUPS.items():
        for name in g.items().names():
            cs.store(group=group, name=f"{name}_schema", node=component_schema(group, name))


# --------------------------------------------------------------------------------------------
# Building a component from its node
# --------------------------------------------------------------------------------------------
def node_fields(group: str, node: DictConfig | dict) -> dict:
    """The implementation's keyword arguments in a node (no ``name``, no common fields)."""
    plain = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else dict(node)
    common = {f.name for f in dataclasses.fields(GROUPS[group].common)} if GROUPS[group].common else set()
    return {k: v for k, v in plain.items() if k != "name" and k not in common}


def build(group: str, node: DictConfig | dict, *runtime, **runtime_kw) -> Any:
    """The implementation a node names, built from its fields (``runtime`` values first). A bad
    value is a one-line ``ValueError`` naming ``group.field``."""
    g = GROUPS[group]
    name = node["name"]
    if name not in g.items():
        raise ValueError(f"{group}.name={name!r} is not allowed: must be one of {', '.join(g.items().names())} "
                         f"(choose an option with {group}=NAME)")
    impl = g.items().get(name)
    kwargs = node_fields(group, node)
    if not (inspect.isfunction(impl) or inspect.isclass(impl)):
        return impl if not kwargs else _refuse(group, name, kwargs)
    accepted = inspect.signature(impl).parameters
    runtime_kw = {k: v for k, v in runtime_kw.items() if k in accepted}  # e.g. robot= only where it is taken
    try:
        return g.items().build(name, *runtime, **runtime_kw, **kwargs)
    except ValueError as exc:
        raise ValueError(_prefixed(group, name, str(exc), kwargs)) from None


def _refuse(group: str, name: str, kwargs: dict):
    raise ValueError(f"{group}={name} takes no fields, got {', '.join(sorted(kwargs))}")


def _prefixed(group: str, name: str, msg: str, kwargs: dict) -> str:
    head = msg.split(" ", 1)[0].rstrip(":,=")
    return f"{group}.{msg}" if head in kwargs else f"{group}={name}: {msg}"
