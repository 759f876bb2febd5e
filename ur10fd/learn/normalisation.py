"""Normalisation stage: min-max bounds fitted on the train split only, ``(f - min) / max(max -
min, eps)``, clipped to [0, 1]; the same bounds serve online and every evaluation set."""

from __future__ import annotations

from typing import Optional, Sequence

import torch


class MinMaxScaler:
    """Per-feature min-max scaling. ``xmin`` / ``xmax``: (F,) float64 in feature units."""

    def __init__(self, xmin: Optional[torch.Tensor] = None, xmax: Optional[torch.Tensor] = None,
                 eps: float = 1e-9, clip: bool = True, feature_names: Sequence[str] = ()):
        self.eps = float(eps)
        self.clip = bool(clip)
        self.feature_names = tuple(feature_names)
        self.xmin = None if xmin is None else torch.as_tensor(xmin, dtype=torch.float64)
        self.xmax = None if xmax is None else torch.as_tensor(xmax, dtype=torch.float64)
        if (self.xmin is None) != (self.xmax is None):
            raise ValueError("xmin and xmax must be given together")
        if self.xmin is not None and self.xmin.shape != self.xmax.shape:
            raise ValueError(f"xmin {tuple(self.xmin.shape)} and xmax {tuple(self.xmax.shape)} differ in shape")

    @property
    def fitted(self) -> bool:
        return self.xmin is not None

    def fit(self, X: torch.Tensor) -> "MinMaxScaler":
        """X: (N, F). Bounds are the per-column extremes."""
        if X.ndim != 2 or X.shape[0] == 0:
            raise ValueError(f"scaler fit needs a non-empty (N, F) tensor, got {tuple(X.shape)}")
        X64 = X.to(torch.float64)
        self.xmin, self.xmax = X64.min(0).values, X64.max(0).values
        return self

    def transform(self, X: torch.Tensor) -> torch.Tensor:
        """(..., F) features -> (..., F) in [0, 1] (if ``clip``), X's dtype."""
        if not self.fitted:
            raise ValueError("scaler is not fitted: call fit(X_train) or load_state_dict first")
        if X.shape[-1] != self.xmin.shape[0]:
            raise ValueError(f"scaler expects {self.xmin.shape[0]} features, got {X.shape[-1]}")
        xmin = self.xmin.to(X.dtype)
        span = torch.clamp(self.xmax - self.xmin, min=self.eps).to(X.dtype)
        U = (X - xmin) / span
        return U.clamp(0.0, 1.0) if self.clip else U

    __call__ = transform

    def state_dict(self) -> dict:
        if not self.fitted:
            raise ValueError("scaler is not fitted; nothing to save")
        return {"xmin": self.xmin.clone(), "xmax": self.xmax.clone(), "eps": self.eps, "clip": self.clip,
                "feature_names": list(self.feature_names)}

    @classmethod
    def from_state_dict(cls, state: dict) -> "MinMaxScaler":
        try:
            return cls(state["xmin"], state["xmax"], state.get("eps", 1e-9), state.get("clip", True),
                       state.get("feature_names", ()))
        except KeyError as exc:
            raise ValueError(f"scaler state is missing {exc.args[0]!r}; expected keys xmin, xmax") from None
