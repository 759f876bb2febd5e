"""What every Hydra entry point shares: where the job writes, the one-line error, the failed-job
record in a sweep, and the closing line."""

from __future__ import annotations

import json
import logging
import sys
import traceback
from pathlib import Path
from typing import Callable, Optional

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


def preflight(prog: str, args: list[str], schema, conf_dir: str | Path) -> None:
    """Check the command-line overrides before Hydra starts: config-group choices, keys, types and
    ranges of every value (every value of a sweep too). The first problem exits with status 2 and
    one line naming the key and what is allowed."""
    try:
        check_overrides(args, schema, conf_dir)
    except ValueError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        sys.exit(2)


def check_overrides(args: list[str], schema, conf_dir: str | Path) -> None:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from ur10fd.config.schema import check_value

    conf_dir = Path(conf_dir)
    groups = {p.name: sorted(f.stem for f in p.glob("*.yaml")) for p in conf_dir.iterdir() if p.is_dir()}
    texts = [a for a in args if not a.startswith("-") and "=" in a]
    try:
        parsed = OverridesParser.create().parse_overrides(texts)
    except HydraException as exc:
        raise ValueError(str(exc).splitlines()[0]) from None
    base = OmegaConf.structured(schema)
    launchers = sorted({f.stem for f in (conf_dir / "hydra" / "launcher").glob("*.yaml")}
                       | {"basic", "joblib", "submitit_local", "submitit_slurm"})
    for ov in parsed:
        key = ov.key_or_group
        if key == "hydra/launcher":
            for v in (list(ov.sweep_iterator()) if ov.is_sweep_override() else [ov.value()]):
                if v not in launchers:
                    raise ValueError(f"hydra/launcher={v} is not allowed: must be one of {', '.join(launchers)}")
            continue
        if key.startswith("hydra") or ov.is_delete():
            continue
        if ov.is_add():
            raise ValueError(f"+{key} is not allowed: the config has a fixed set of keys (write {key}=... for a "
                             "key it has; `python -m ... --cfg job` lists them)")
        values = list(ov.sweep_iterator()) if ov.is_sweep_override() else [ov.value()]
        if key in groups:
            for v in values:
                if v not in groups[key] and not (key == "experiment" and v is None):
                    raise ValueError(f"{key}={v} is not allowed: must be one of {', '.join(groups[key])}")
            continue
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(base, parent) if parent else base
        if not OmegaConf.is_dict(node) or leaf not in node.keys():
            known = ", ".join(sorted(node.keys())) if OmegaConf.is_dict(node) else ""
            raise ValueError(f"unknown key {key!r}; allowed{' under ' + parent if parent else ''}: {known}")
        for v in values:
            trial = OmegaConf.structured(schema)
            try:
                OmegaConf.update(trial, key, v, merge=True)
            except OmegaConfBaseException as exc:
                raise ValueError(f"{key}={v!r} is not allowed: {str(exc).splitlines()[0]}") from None
            check_value(key, OmegaConf.select(trial, key))
