"""JSON results written atomically."""

from __future__ import annotations

import json
import math
from pathlib import Path

import torch


def write_json(path: Path, obj: dict) -> None:
    """Write JSON atomically (temp file + rename) so a reader never sees half a file. A write that
    fails (a full disk) leaves the earlier file as it was and no temporary file; its ``OSError``
    names ``path``."""
    path = Path(path)
    text = json.dumps(obj, indent=2, default=_json_default, allow_nan=True)
    write_atomic(path, text.encode())


def write_atomic(path: Path, data: bytes) -> None:
    """``data`` into ``path`` through a temporary file ``.<name>.tmp`` beside it and a rename: a
    reader sees the old file or the new one; on a failure (e.g. ENOSPC) the temporary file is
    removed and the ``OSError`` (its ``filename`` set to ``path`` if it named none, or the
    temporary file) is raised."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_bytes(data)
        tmp.replace(path)
    except BaseException as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename in (None, str(tmp)):
            exc.filename = str(path)
        raise


def _json_default(o):
    if isinstance(o, torch.Tensor):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, float) and math.isnan(o):
        return None
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


