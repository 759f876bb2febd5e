"""What every Hydra entry point shares: where the job writes, the one-line error, the failed-job
record in a sweep, and the closing line."""

from __future__ import annotations

import json
import logging
import sys
import traceback
from pathlib import Path
from typing import Callable, Optional

from omegaconf import DictConfig

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

log = logging.getLogger("ur10fd")

#: what a job leaves: its result (train / evaluate, monitor, export) or its error
RESULT_FILES = ("metrics.json", "summary.json", "export.json", "error.json")


def run_job(prog: str, work: Callable[[Path, list], dict], closing: Callable[[dict, Path], str]) -> Optional[dict]:
    """Run ``work(out_dir, overrides)`` in Hydra's output directory.

    A ``ValueError`` (bad input) is one line on stderr; in a single run it exits with status 2,
    before any work. In a multirun a failing job writes ``error.json`` beside its log, is listed
    in the sweep summary, and the sweep goes on (the summary callback sets the exit status).
    """
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    multirun = hc.mode == RunMode.MULTIRUN
    for name in RESULT_FILES:  # a reused job directory: keep an earlier result, but not as this job's
        old = out_dir / name
        if old.is_file():
            old.replace(old.with_name(old.stem + ".prev.json"))
    try:
        result = work(out_dir, overrides)
    except Exception as exc:  # noqa: BLE001 - the job boundary: record it, keep the sweep alive
        one_line = f"{type(exc).__name__}: {exc}" if not isinstance(exc, ValueError) else str(exc)
        one_line = one_line.splitlines()[0] if one_line else type(exc).__name__
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "error.json").write_text(json.dumps(
            {"status": "failed", "error": one_line, "overrides": overrides,
             "traceback": traceback.format_exc()}, indent=2))
        print(f"{prog}: error: {one_line}", file=sys.stderr)
        if not multirun:
            if not isinstance(exc, ValueError):
                raise  # not a user error: show the traceback
            sys.exit(2)
        log.error("job failed: %s", one_line)
        return None
    print(f"{prog}: {closing(result, out_dir)}")
    return result


def preflight(prog: str, args: list[str], config_name: str, check: Callable[[DictConfig], None]) -> None:
    """Check the command-line overrides before Hydra starts: config-group choices, keys, types and
    ranges of every value (every value of a sweep too), then ``check`` on the composed config of
    each value. The first problem exits with status 2 and one line naming the key and what is
    allowed."""
    try:
        check_overrides(args, config_name, check)
    except ValueError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        sys.exit(2)


def _values(ov) -> list:
    return list(ov.sweep_iterator()) if ov.is_sweep_override() else [ov.value()]


def _text(key: str, value) -> str:
    from hydra.core.override_parser.types import Override

    return f"{key}={Override._get_value_element_as_str(value)}"


def check_overrides(args: list[str], config_name: str, check: Optional[Callable[[DictConfig], None]] = None) -> None:
    """Raise a one-line ``ValueError`` for the first override of ``args`` that the config
    ``config_name`` does not allow (see :func:`preflight`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    from ur10fd.config.compose import compose_config
    from ur10fd.resources import conf_dir

    root = conf_dir()
    groups = {p.name: sorted(f.stem for f in p.glob("*.yaml")) for p in root.iterdir() if p.is_dir()}
    texts = [a for a in args if not a.startswith("-") and "=" in a]
    try:
        parsed = OverridesParser.create().parse_overrides(texts)
    except HydraException as exc:
        raise ValueError(str(exc).splitlines()[0]) from None
    launchers = sorted({f.stem for f in (root / "hydra" / "launcher").glob("*.yaml")}
                       | {"basic", "joblib", "submitit_local", "submitit_slurm"})
    group_ovs, key_ovs = [], []
    for ov in parsed:
        key = ov.key_or_group
        if key == "hydra/launcher":
            for v in _values(ov):
                if v not in launchers:
                    raise ValueError(f"hydra/launcher={v} is not allowed: must be one of {', '.join(launchers)}")
            continue
        if key.startswith("hydra") or ov.is_delete():
            continue
        if ov.is_add():
            raise ValueError(f"+{key} is not allowed: the config has a fixed set of keys (write {key}=... for a "
                             "key it has; `python -m ... --cfg job` lists them)")
        if key in groups:
            for v in _values(ov):
                if v not in groups[key] and not (key == "experiment" and v is None):
                    raise ValueError(f"{key}={v} is not allowed: must be one of {', '.join(groups[key])}")
            group_ovs.append(ov)
        else:
            key_ovs.append(ov)
    first = {ov.key_or_group: _text(ov.key_or_group, _values(ov)[0]) for ov in group_ovs + key_ovs}
    base = _compose(compose_config, config_name, [first[ov.key_or_group] for ov in group_ovs])
    for ov in key_ovs:
        _check_key(base, ov.key_or_group, _values(ov))
    # every value of every override, the others at their first value, composed and checked whole
    runs = [list(first.values())]
    for ov in group_ovs + key_ovs:
        for v in _values(ov)[1:]:
            runs.append([_text(ov.key_or_group, v) if o.key_or_group == ov.key_or_group else first[o.key_or_group]
                         for o in group_ovs + key_ovs])
    for overrides in runs:
        cfg = _compose(compose_config, config_name, overrides)
        if check is not None:
            check(cfg)


def _compose(compose_config, config_name: str, overrides: list[str]) -> DictConfig:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        return compose_config(config_name, overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        cause = exc.__cause__ or exc
        raise ValueError(f"{' '.join(overrides)}: {str(cause).splitlines()[0]}") from None


def _check_key(base: DictConfig, key: str, values: list) -> None:
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from ur10fd.config.schema import check_value

    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(base, parent) if parent else base
    if not OmegaConf.is_dict(node) or leaf not in node.keys():
        known = ", ".join(sorted(k for k in node.keys() if k != "hydra")) if OmegaConf.is_dict(node) else ""
        raise ValueError(f"unknown key {key!r}; allowed{' under ' + parent if parent else ''}: {known}")
    for v in values:
        trial = base.copy()
        try:
            OmegaConf.update(trial, key, v, merge=True)
            value = OmegaConf.select(trial, key)
        except OmegaConfBaseException as exc:
            raise ValueError(f"{key}={v!r} is not allowed: {str(exc).splitlines()[0]}") from None
        check_value(key, value)
