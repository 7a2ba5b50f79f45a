"""The lone-chair placement study: its table, one cell."""

from __future__ import annotations

import pytest

from experiments.chair_placement import main


def test_the_table_prints_a_cell_per_distance_and_view(capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    main(["--reach", "3", "--views", "180", "--seeds", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("mean error along / across")
    # Seen from behind 3 m out the back rest places it within a few centimetres.
    cell = lines[1].split("180:")[1].strip()
    along, across = (float(v) for v in cell.split("/"))
    assert lines[1].startswith(" 3.0 m") and abs(along) <= 0.05 and abs(across) <= 0.05
