"""A Python value as Hydra override text (for the config fuzz tests)."""

import math


def override_text(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, list):
        return "[" + ",".join(override_text(x) for x in v) + "]"
    return str(v)
