"""Composing a config from Python (tests, preflight, evaluation), with the package's config
directory and schemas, inside or outside a running Hydra application."""

from __future__ import annotations

from typing import Sequence

from omegaconf import DictConfig

from ur10fd.resources import conf_dir


def compose_config(config_name: str, overrides: Sequence[str] = ()) -> DictConfig:
    """``config_name`` (``train``, ``evaluate``, ``monitor``, ``export``) with ``overrides``
    applied, as ``python -m ur10fd.<entry>`` would compose it (the ``hydra`` node left out)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from ur10fd.config.schema import register_schema

    register_schema()
    if GlobalHydra.instance().is_initialized():
        return compose(config_name=config_name, overrides=list(overrides))
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose(config_name=config_name, overrides=list(overrides))
