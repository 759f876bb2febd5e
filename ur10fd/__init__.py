"""ur10fd: which joint of a serial arm has drifted, from the pose of its end effector.

The package follows the data flow, one subpackage per layer, each importing only the layers
before it: :mod:`ur10fd.sim` (robot, trajectory, faults, measurement, plant) ->
:mod:`ur10fd.learn` (features, normalisation, data, models, optimisers, tasks, metrics, trainer)
-> :mod:`ur10fd.io` (checkpoints, logs, export, TensorBoard, plots) -> :mod:`ur10fd.online`
(per-sample stages, decision, sources, stream, views) -> :mod:`ur10fd.config` ->
:mod:`ur10fd.jobs` -> the thin entry points (``python -m ur10fd.train`` ...).

The public API is importable from here (loaded on first use, so ``import ur10fd`` stays cheap)::

    from ur10fd import load_robot, load_diagnoser, seed_dataset
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> module that defines it
_PUBLIC = {
    "load_robot": "ur10fd.sim.kinematics",
    "Robot": "ur10fd.sim.kinematics",
    "make_trajectory": "ur10fd.sim.trajectory",
    "FaultSpec": "ur10fd.sim.faults",
    "seed_dataset": "ur10fd.learn.data",
    "scenario_dataset": "ur10fd.learn.data",
    "load_diagnoser": "ur10fd.io.checkpoint",
    "Diagnoser": "ur10fd.io.checkpoint",
    "commission": "ur10fd.io.commissioning",
    "load_commissioning": "ur10fd.io.commissioning",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ur10fd' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
