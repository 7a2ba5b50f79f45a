"""The base of every configuration model: frozen (a run's settings cannot change under it)
and strict (an unknown key is an error, never silently ignored)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class FrozenModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
