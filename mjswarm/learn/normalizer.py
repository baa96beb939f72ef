"""Running mean / variance of value targets, so the critic regresses unit-scale numbers."""

from __future__ import annotations

import torch


class ValueNormalizer:
    """Tracks the mean and variance of returns (Chan's parallel update) and maps values to and
    from the normalised scale the critic predicts in. Disabled, it is the identity."""

    def __init__(self, enabled: bool = True, eps: float = 1e-5) -> None:
        self.enabled = enabled
        self.eps = eps
        self.mean = torch.zeros((), dtype=torch.float64)
        self.var = torch.ones((), dtype=torch.float64)
        self.count = torch.zeros((), dtype=torch.float64)

    def update(self, x: torch.Tensor) -> None:
        if not self.enabled:
            return
        x = x.detach().double().flatten().cpu()
        n = x.numel()
        if n == 0:
            return
        b_mean, b_var = x.mean(), x.var(unbiased=False)
        total = self.count + n
        delta = b_mean - self.mean
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.mean = self.mean + delta * n / total
        self.var = m2 / total
        self.count = total

    @property
    def std(self) -> torch.Tensor:
        return torch.sqrt(self.var.clamp_min(self.eps))

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        if not self.enabled:
            return x
        return ((x - self.mean.to(x)) / self.std.to(x)).to(x.dtype)

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        if not self.enabled:
            return x
        return (x * self.std.to(x) + self.mean.to(x)).to(x.dtype)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {
            "mean": self.mean.clone(),
            "var": self.var.clone(),
            "count": self.count.clone(),
            "enabled": torch.tensor(self.enabled),
        }

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.mean = state["mean"].double().clone()
        self.var = state["var"].double().clone()
        self.count = state["count"].double().clone()
        self.enabled = bool(state["enabled"])
