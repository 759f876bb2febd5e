"""Where the package's own files are, installed or in a source checkout: the Hydra configs
(``conf/``), the URDFs (``urdf/``) and the shipped assets (the study's exported network, its
published tables, pretrained models). Nothing here reads outside the package or the repository.

``conf/`` and ``urdf/`` sit at the repository's top level; a wheel carries them inside the package
(``ur10fd/conf``, ``ur10fd/urdf``, see ``pyproject.toml``), so both places are looked up.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
ASSETS_DIR = PACKAGE_DIR / "assets"

#: Models shipped inside the package, loadable by name (``checkpoint=study``, ``load_diagnoser("study")``).
SHIPPED_MODELS = {
    "study": ASSETS_DIR / "models" / "study.json",  # the seed study's exported 6-13-13-7 network (200 Hz, 0.5 deg)
}


def _top_level(name: str) -> Path:
    for candidate in (PACKAGE_DIR / name, PACKAGE_DIR.parent / name):  # a wheel; a source checkout
        if candidate.is_dir():
            return candidate
    raise RuntimeError(f"ur10fd's {name}/ folder is missing from {PACKAGE_DIR} and {PACKAGE_DIR.parent}: "
                       "reinstall ur10fd (pip install .)")


def conf_dir() -> Path:
    """The Hydra config directory (``train.yaml``, ``evaluate.yaml``, groups)."""
    return _top_level("conf")


def urdf_dir() -> Path:
    """The directory of the shipped URDFs (``ur10.urdf``, ...)."""
    return _top_level("urdf")


def paper_tables() -> Path:
    """The study's published Tables III, V and VI (JSON; provenance in ``assets/PROVENANCE.md``)."""
    return ASSETS_DIR / "paper_tables.json"


def shipped_model(name: str) -> Path:
    """The file of a shipped model by name; ``ValueError`` naming the allowed names otherwise."""
    try:
        return SHIPPED_MODELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"no shipped model {name!r}; shipped: {', '.join(sorted(SHIPPED_MODELS))}") from None
