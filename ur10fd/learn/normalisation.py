"""Normalisation stage: a scaler fitted on the train split only; the same fitted scaler serves
online and every evaluation set.

Scalers are registered by name (the ``scaler/`` config group):

- ``minmax`` (default, the study's): ``(f - min) / max(max - min, eps)``, clipped to [0, 1];
- ``zscore``: ``(f - mean) / std`` with ``std`` the training standard deviation (population,
  ``ddof=0``) floored at ``eps``, optionally clipped to ``[-clip, clip]`` (default: not clipped).

Every scaler has one interface: ``fit(X)``, ``transform(X)`` / ``__call__``, ``state_dict()``
(with a ``kind`` key) and ``from_state_dict(state)``; :func:`scaler_from_state` rebuilds any of
them from its state (a state without ``kind`` is a min-max one: old checkpoints and the study's
exported network).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import torch

from ur10fd.registry import Registry

SCALERS: Registry = Registry("scaler")


class Scaler:
    """The common interface. ``kind``: the registry name (the ``kind`` of its state)."""

    kind: str = ""
    feature_names: tuple[str, ...] = ()

    @property
    def fitted(self) -> bool:
        raise NotImplementedError

    @property
    def n_features(self) -> int:
        raise NotImplementedError

    def fit(self, X: torch.Tensor) -> "Scaler":
        raise NotImplementedError

    def transform(self, X: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def __call__(self, X: torch.Tensor) -> torch.Tensor:
        return self.transform(X)

    def state_dict(self) -> dict:
        raise NotImplementedError

    @classmethod
    def from_state_dict(cls, state: dict) -> "Scaler":
        raise NotImplementedError

    def _check_fit_input(self, X: torch.Tensor) -> torch.Tensor:
        if not isinstance(X, torch.Tensor) or X.ndim != 2 or X.shape[0] == 0:
            shape = tuple(X.shape) if isinstance(X, torch.Tensor) else type(X).__name__
            raise ValueError(f"scaler fit needs a non-empty (N, F) tensor, got {shape}")
        return X.to(torch.float64)

    def _check_transform_input(self, X: torch.Tensor) -> None:
        if not self.fitted:
            raise ValueError("scaler is not fitted: call fit(X_train) or load_state_dict first")
        if X.shape[-1] != self.n_features:
            raise ValueError(f"scaler expects {self.n_features} features, got {X.shape[-1]}")


def _tensor64(x) -> Optional[torch.Tensor]:
    return None if x is None else torch.as_tensor(x, dtype=torch.float64)


@SCALERS.register("minmax")
class MinMaxScaler(Scaler):
    """Per-feature min-max scaling. ``xmin`` / ``xmax``: (F,) float64 in feature units."""

    kind = "minmax"

    def __init__(self, xmin: Optional[torch.Tensor] = None, xmax: Optional[torch.Tensor] = None,
                 eps: float = 1e-9, clip: bool = True, feature_names: Sequence[str] = ()):
        self.eps = float(eps)
        self.clip = bool(clip)
        self.feature_names = tuple(feature_names)
        if not (math.isfinite(self.eps) and self.eps > 0):
            raise ValueError(f"eps must be a finite number > 0, got {eps!r}")
        self.xmin, self.xmax = _tensor64(xmin), _tensor64(xmax)
        if (self.xmin is None) != (self.xmax is None):
            raise ValueError("xmin and xmax must be given together")
        if self.xmin is not None and self.xmin.shape != self.xmax.shape:
            raise ValueError(f"xmin {tuple(self.xmin.shape)} and xmax {tuple(self.xmax.shape)} differ in shape")

    @property
    def fitted(self) -> bool:
        return self.xmin is not None

    @property
    def n_features(self) -> int:
        return int(self.xmin.shape[0])

    def fit(self, X: torch.Tensor) -> "MinMaxScaler":
        """X: (N, F). Bounds are the per-column extremes."""
        X64 = self._check_fit_input(X)
        self.xmin, self.xmax = X64.min(0).values, X64.max(0).values
        return self

    @property
    def span(self) -> torch.Tensor:
        """``max(xmax - xmin, eps)``, (F,) float64."""
        return torch.clamp(self.xmax - self.xmin, min=self.eps)

    def transform(self, X: torch.Tensor) -> torch.Tensor:
        """(..., F) features -> (..., F) in [0, 1] (if ``clip``), X's dtype."""
        self._check_transform_input(X)
        xmin = self.xmin.to(X.dtype)
        span = torch.clamp(self.xmax - self.xmin, min=self.eps).to(X.dtype)
        U = (X - xmin) / span
        return U.clamp(0.0, 1.0) if self.clip else U

    __call__ = transform

    def state_dict(self) -> dict:
        if not self.fitted:
            raise ValueError("scaler is not fitted; nothing to save")
        return {"kind": self.kind, "xmin": self.xmin.clone(), "xmax": self.xmax.clone(), "eps": self.eps,
                "clip": self.clip, "feature_names": list(self.feature_names)}

    @classmethod
    def from_state_dict(cls, state: dict) -> "MinMaxScaler":
        try:
            return cls(state["xmin"], state["xmax"], state.get("eps", 1e-9), state.get("clip", True),
                       state.get("feature_names", ()))
        except KeyError as exc:
            raise ValueError(f"scaler state is missing {exc.args[0]!r}; expected keys xmin, xmax") from None


@SCALERS.register("zscore")
class ZScoreScaler(Scaler):
    """Per-feature standardisation ``(f - mean) / std``. ``mean`` / ``std``: (F,) float64 in
    feature units, ``std`` the population standard deviation of the training data floored at
    ``eps`` (so it is > 0 for a constant feature); ``clip``: null (default) or a bound > 0, the
    scaled values then clipped to ``[-clip, clip]``."""

    kind = "zscore"

    def __init__(self, mean: Optional[torch.Tensor] = None, std: Optional[torch.Tensor] = None,
                 eps: float = 1e-6, clip: Optional[float] = None, feature_names: Sequence[str] = ()):
        if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not (math.isfinite(eps) and eps > 0):
            raise ValueError(f"eps must be a finite number > 0, got {eps!r}")
        if clip is not None and (isinstance(clip, bool) or not isinstance(clip, (int, float))
                                 or not (math.isfinite(clip) and clip > 0)):
            raise ValueError(f"clip must be null (no clipping) or a finite number > 0, got {clip!r}")
        self.eps = float(eps)
        self.clip = None if clip is None else float(clip)
        self.feature_names = tuple(feature_names)
        self.mean, self.std = _tensor64(mean), _tensor64(std)
        if (self.mean is None) != (self.std is None):
            raise ValueError("mean and std must be given together")
        if self.mean is not None:
            if self.mean.ndim != 1 or self.mean.shape != self.std.shape:
                raise ValueError(f"mean {tuple(self.mean.shape)} and std {tuple(self.std.shape)} must be (F,) each")
            if not bool((self.std > 0).all()):
                raise ValueError("std must be > 0 for every feature")

    @property
    def fitted(self) -> bool:
        return self.mean is not None

    @property
    def n_features(self) -> int:
        return int(self.mean.shape[0])

    def fit(self, X: torch.Tensor) -> "ZScoreScaler":
        """X: (N, F): the per-column mean and (population) standard deviation, floored at eps."""
        X64 = self._check_fit_input(X)
        self.mean = X64.mean(0)
        self.std = torch.clamp(X64.std(0, correction=0), min=self.eps)
        return self

    def transform(self, X: torch.Tensor) -> torch.Tensor:
        """(..., F) features -> (..., F) standardised (clipped to [-clip, clip] if set), X's dtype."""
        self._check_transform_input(X)
        U = (X - self.mean.to(X.dtype)) / torch.clamp(self.std, min=self.eps).to(X.dtype)
        return U if self.clip is None else U.clamp(-self.clip, self.clip)

    __call__ = transform

    def state_dict(self) -> dict:
        if not self.fitted:
            raise ValueError("scaler is not fitted; nothing to save")
        return {"kind": self.kind, "mean": self.mean.clone(), "std": self.std.clone(), "eps": self.eps,
                "clip": self.clip, "feature_names": list(self.feature_names)}

    @classmethod
    def from_state_dict(cls, state: dict) -> "ZScoreScaler":
        try:
            return cls(state["mean"], state["std"], state.get("eps", 1e-6), state.get("clip"),
                       state.get("feature_names", ()))
        except KeyError as exc:
            raise ValueError(f"scaler state is missing {exc.args[0]!r}; expected keys mean, std") from None


def scaler_kind(state) -> str:
    """The ``kind`` of a scaler state (none recorded: ``minmax``); one line for anything else."""
    if not isinstance(state, dict):
        raise ValueError(f"scaler state must be a dict, got {type(state).__name__}")
    kind = state.get("kind", "minmax")
    if not isinstance(kind, str) or kind not in SCALERS:
        raise ValueError(f"scaler kind {kind!r} is not allowed: must be one of {', '.join(SCALERS.names())}"[:300])
    return kind


def scaler_from_state(state: dict) -> Scaler:
    """The scaler a state dict describes, by its ``kind`` (no ``kind``: min-max)."""
    return SCALERS.get(scaler_kind(state)).from_state_dict(state)
