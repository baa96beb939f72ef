"""Cell records on disk: ``OUT/cells/<cell id>.json``, each written atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mjswarm.atomic import atomic_write_text, json_safe


class CellStore:
    """Reads and writes the records of one grid's output directory."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out = Path(out_dir)
        self.dir = self.out / "cells"

    def path(self, cell_id: str) -> Path:
        return self.dir / f"{cell_id}.json"

    def write(self, record: dict[str, Any]) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        # JSON without NaN / inf (they become null), so every record parses strictly
        atomic_write_text(self.path(record["id"]), json.dumps(json_safe(record), indent=1, allow_nan=False))

    def read(self, cell_id: str) -> dict[str, Any] | None:
        path = self.path(cell_id)
        if not path.is_file():
            return None
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            return None  # a torn file from another writer: treat the cell as not run

    def any(self) -> bool:
        return self.dir.is_dir() and any(self.dir.glob("*.json"))
