"""The base of every configuration model: frozen (a run's settings cannot change under it)
and strict (an unknown key is an error, never silently ignored)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Self

import yaml
from pydantic import BaseModel, ConfigDict

from seatcane_common.errors import SeatcaneError


class FrozenModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    def updated(self, **changes: Any) -> Self:
        """A copy with ``changes``, validated as the configuration file's values are
        (``model_copy`` does not: ``kind="none"`` would stay a string, not the enum)."""
        return self.model_validate({**self.model_dump(), **changes})


def read_yaml_mapping(path: Path, error: type[SeatcaneError], what: str) -> dict[str, Any]:
    """A YAML file holding a mapping (an empty file is an empty one); anything else raises
    ``error`` naming the file and ``what`` it should have been."""
    try:
        loaded = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except (OSError, yaml.YAMLError) as exc:
        raise error(f"{path}: cannot read the {what}: {exc}") from exc
    if loaded is not None and not isinstance(loaded, dict):
        raise error(f"{path}: a {what} must be a YAML mapping")
    return loaded or {}
