"""Checkpoints: plain tensors and dicts, loadable with ``torch.load(..., weights_only=True)``.

A checkpoint holds the resolved config as a YAML string, the learner state (weights, Adam
states, value normaliser, RNG states) and the training counters. Writes are atomic (a
temporary file renamed into place), so a run killed mid-save keeps its previous checkpoint.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
import yaml

FORMAT = "mjswarm-checkpoint-v1"


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be used: missing, corrupt, foreign or mismatched."""


def save_checkpoint(path: str | Path, config_yaml: str, learner: dict[str, Any], counters: dict[str, Any]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "config": config_yaml, "learner": learner, "counters": counters}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read and check a checkpoint; raises CheckpointError with the reason."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # torch raises many types for truncated / foreign files
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or not a torch file: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(
            f"checkpoint {str(path)!r} is not an mjswarm checkpoint (format {found!r}, expected {FORMAT!r})"
        )
    for key in ("config", "learner", "counters"):
        if key not in data:
            raise CheckpointError(f"checkpoint {str(path)!r} lacks {key!r}")
    return data


def checkpoint_config(data: dict[str, Any]) -> dict[str, Any]:
    """The resolved config stored in a checkpoint, as plain data."""
    cfg = yaml.safe_load(data["config"])
    if not isinstance(cfg, dict):
        raise CheckpointError("checkpoint config is not a mapping")
    return cfg


def resolve_checkpoint(path: str | Path, prefer: tuple[str, ...] = ("final.pt", "best.pt", "last.pt")) -> Path:
    """A checkpoint file, or the preferred one inside a run directory (RUN/checkpoints/...)."""
    path = Path(path)
    if path.is_dir():
        for name in prefer:
            for cand in (path / "checkpoints" / name, path / name):
                if cand.is_file():
                    return cand
        raise CheckpointError(f"run directory {str(path)!r} holds none of {list(prefer)} under checkpoints/")
    return path
