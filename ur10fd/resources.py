"""Where the package's own files are, installed or in a source checkout: the Hydra configs
(``conf/``), the URDFs (``urdf/``) and the shipped assets (the study's exported network, its
published tables, pretrained models). Nothing here reads outside the package or the repository.

``conf/`` and ``urdf/`` sit at the repository's top level; a wheel carries them inside the package
(``ur10fd/conf``, ``ur10fd/urdf``, see ``pyproject.toml``), so both places are looked up.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

PACKAGE_DIR = Path(__file__).resolve().parent
ASSETS_DIR = PACKAGE_DIR / "assets"

#: Models shipped inside the package, loadable by name (``checkpoint=study``, ``load_diagnoser("study")``).
SHIPPED_MODELS = {
    "study": ASSETS_DIR / "models" / "study.json",  # the seed study's exported 6-13-13-7 network (200 Hz, 0.5 deg)
    "workspace": ASSETS_DIR / "models" / "workspace.pt",  # any motion: experiment=workspace, seed 0 (issue 10)
    "workspace_multi": ASSETS_DIR / "models" / "workspace_multi.pt",  # several faulty joints and their offsets (issue 11)
    "workspace_seq": ASSETS_DIR / "models" / "workspace_seq.pt",  # a causal sequence model for noisy poses (issue 11)
}

#: The SHA-256 of each shipped model's file, verified whenever it is loaded (a damaged or edited
#: package file is refused, not served). A new entry in :data:`SHIPPED_MODELS` needs one here.
SHIPPED_SHA256 = {
    "study": "54621b21eeed9ffb9ce720a160a5408d55da5845de8cee6ca9d6e17c2bcfd54c",
    "workspace": "38de8e2c4cd916501a4c8d1d842297c36525f54b638973181aa5e29b078da7fc",
    "workspace_multi": "087fef5f9f7bcb569ecfacc81b0f13592d843f87d9ed2c85271256cd36b14c57",
    "workspace_seq": "e9e9673e3355f75941301f2ca5c2d925b647ba4b6b25a6ea7bfd49d65b89d88b",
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


def shipped_sha256(path: str | Path) -> Optional[str]:
    """The recorded SHA-256 of ``path`` if it is a shipped model's file (``checkpoint=study`` resolves to one),
    else None; a shipped model without a recorded digest is a ``RuntimeError`` (a packaging bug)."""
    try:
        resolved = Path(path).resolve()
    except (OSError, RuntimeError, TypeError):
        return None
    for name, file in SHIPPED_MODELS.items():
        if file.resolve() == resolved:
            if name not in SHIPPED_SHA256:
                raise RuntimeError(f"shipped model {name!r} has no SHA-256 in ur10fd.resources.SHIPPED_SHA256")
            return SHIPPED_SHA256[name]
    return None
