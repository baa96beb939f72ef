"""Data files that ship with the package: rover MJCF assets and the config presets.

Both are read through ``importlib.resources``, so a checkout and an installed wheel behave alike:
in the repository ``mjswarm/assets`` and ``mjswarm/configs`` are symlinks to the top-level
``assets/`` and ``configs/`` (one copy of each file), and the wheel holds real copies.

A config is named by a path (``configs/quick.yaml``, any YAML file) or by a packaged preset:
``quick``, ``mujoco/slide``, ``thesis/ippo_mixed_rich.yaml`` or ``configs/quick.yaml`` from any
directory. An existing file always wins, so checkout paths keep meaning what they meant.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mjswarm.typedconfig import ConfigError

__all__ = ["data_path", "preset_names", "resolve_config", "rover_asset"]


def data_path(*parts: str) -> Path:
    """A packaged data file or folder as a real path (MuJoCo and ``base:`` includes need file paths)."""
    found = resources.files("mjswarm").joinpath(*parts)
    if not isinstance(found, Path):  # a zip import: pip never installs that way, so say so plainly
        raise RuntimeError(f"mjswarm's data files are not on disk ({found}); install the wheel unzipped")
    return found


def rover_asset(file_name: str) -> Path:
    """A packaged rover MJCF file (``assets/rovers/<file_name>``)."""
    return data_path("assets", "rovers", file_name)


def preset_names() -> list[str]:
    """Every packaged config preset, as ``--config`` accepts it (``quick``, ``mujoco/slide``, ...)."""
    root = data_path("configs")
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))


def resolve_config(name: str | Path) -> Path:
    """The YAML file for ``--config``: an existing file as given, else the packaged preset of that name.

    Raises ConfigError naming the available presets when neither exists.
    """
    path = Path(name)
    if path.exists():
        return path
    key = path.as_posix()
    key = key.removeprefix("configs/").removesuffix(".yaml")
    candidate = data_path("configs", f"{key}.yaml")
    if key and not Path(key).is_absolute() and ".." not in Path(key).parts and candidate.is_file():
        return candidate
    raise ConfigError(
        f"config file {str(name)!r} does not exist and is not a packaged preset; presets: {', '.join(preset_names())}"
    )
