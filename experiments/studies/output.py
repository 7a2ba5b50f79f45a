"""What every study's outputs share: CSV rows, text tables, the failed trials, numbers."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.studies.runner import Row


def write_csv(rows: Iterable[Mapping[str, Any]], columns: Sequence[str], path: Path) -> Path:
    with path.open("w", newline="", encoding="utf-8") as sink:
        writer = csv.DictWriter(sink, fieldnames=list(columns))
        writer.writeheader()
        writer.writerows(rows)
    return path


def text_table(rows: Sequence[Sequence[str]]) -> list[str]:
    """Left-aligned columns, the first row a header underlined."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return lines


def error_text(row: Row) -> str | None:
    error = row.get("error")
    return None if error is None else f"{error['type']}: {error['message']}"


def failures(rows: Iterable[Row]) -> list[dict[str, Any]]:
    """The failed trials, each with what reproduces it (its key and seed) and its error."""
    return [{"key": r["key"], "seed": r["seed"], "error": r["error"]}
            for r in rows if r["status"] == "failed"]


def failure_lines(failed: Sequence[Mapping[str, Any]]) -> list[str]:
    if not failed:
        return []
    return ["", f"{len(failed)} trial(s) failed:",
            *(f"  {f['key']} (seed {f['seed']}): {f['error']['type']}: "
              f"{f['error']['message']}" for f in failed)]


def number(value: float | None, digits: int, unit: str = "") -> str:
    return "—" if value is None else f"{value:.{digits}f}{unit}"


def finite_mean(values: Iterable[Any]) -> float | None:
    """The mean of the finite values (a metric a trial could not compute is None or NaN)."""
    finite = [float(v) for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(finite)) if finite else None
