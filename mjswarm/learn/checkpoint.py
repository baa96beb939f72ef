"""Checkpoints: plain tensors and dicts, loadable with ``torch.load(..., weights_only=True)``.

A training checkpoint holds the resolved config as a YAML string, the learner state (weights,
Adam states, value normaliser, RNG states) and the training counters. A *policy file* holds the
config, the actor's weights and the counters only (~50 KB instead of MBs): what a run deploys
and what the repository commits. Writes are atomic (a temporary file renamed into place), so a
run killed mid-save keeps its previous file; the temporary name carries the process id, and a
failed write (disk full) removes its temporary file and raises CheckpointError.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
import yaml

from mjswarm.atomic import replacing
from mjswarm.typedconfig import one_line_yaml_error

FORMAT = "mjswarm-checkpoint-v1"
POLICY_FORMAT = "mjswarm-policy-v1"
REQUIRED = {FORMAT: ("config", "learner", "counters"), POLICY_FORMAT: ("config", "actor", "counters")}


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be used: missing, corrupt, foreign or mismatched."""


def save_checkpoint(path: str | Path, config_yaml: str, learner: dict[str, Any], counters: dict[str, Any],
                    env: dict[str, Any] | None = None) -> None:
    """``env``: the environment state (``SwarmEnv.state_dict`` plus the current observation) for a
    bit-identical resume; optional (older checkpoints and the MuJoCo backend have none)."""
    path = Path(path)
    payload = {"format": FORMAT, "config": config_yaml, "learner": learner, "counters": counters}
    if env is not None:
        payload["env"] = env
    _save_atomic(path, payload)


def save_policy(path: str | Path, config_yaml: str, actor: dict[str, Any], counters: dict[str, Any]) -> None:
    """The deployable part of a run: config, actor weights and counters."""
    _save_atomic(Path(path), {"format": POLICY_FORMAT, "config": config_yaml, "actor": actor, "counters": counters})


def _save_atomic(path: Path, payload: dict[str, Any]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path, hidden=False) as tmp:  # NAME.PID.tmp, removed when the save fails
            torch.save(payload, tmp)
    except (OSError, RuntimeError) as exc:  # torch reports a failed write (disk full) as RuntimeError
        raise CheckpointError(f"could not write {str(path)!r} (the previous file is kept): {_reason(exc)}") from exc


def _reason(exc: BaseException) -> str:
    """The first line of an error, without torch's advice to load with weights_only=False."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if "weights_only" in str(exc) or "Weights only load failed" in text:
        return "it holds Python objects other than tensors and plain data (refused: only weights_only loads are safe)"
    return text


def load_checkpoint(
    path: str | Path, map_location: str | torch.device = "cpu", formats: tuple[str, ...] = (FORMAT,)
) -> dict[str, Any]:
    """Read and check a file of one of ``formats``; raises CheckpointError with the reason."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # torch raises many types for truncated / foreign files
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or not a torch file: {_reason(exc)}") from exc
    if not isinstance(data, dict) or data.get("format") not in formats:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        expected = " or ".join(repr(f) for f in formats)
        raise CheckpointError(
            f"checkpoint {str(path)!r} is not an mjswarm checkpoint (format {found!r}, expected {expected})"
        )
    for key in REQUIRED[data["format"]]:
        if key not in data:
            raise CheckpointError(f"checkpoint {str(path)!r} lacks {key!r}")
    for key, kind in (("config", str), ("learner", dict), ("actor", dict), ("counters", dict)):
        if key in REQUIRED[data["format"]] and not isinstance(data[key], kind):
            raise CheckpointError(
                f"checkpoint {str(path)!r}: {key!r} must be a {kind.__name__}, got {type(data[key]).__name__}"
            )
    return data


def checkpoint_config(data: dict[str, Any]) -> dict[str, Any]:
    """The resolved config stored in a checkpoint, as plain data."""
    try:
        cfg = yaml.safe_load(data["config"])
    except yaml.YAMLError as exc:
        raise CheckpointError(f"checkpoint config is not valid YAML: {one_line_yaml_error(exc)}") from exc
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
