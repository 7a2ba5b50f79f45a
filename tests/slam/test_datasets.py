"""Our backend on the real datasets (Victoria Park, INTEL) and on broken dataset files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from seatcane.cli import app
from slam.dataset_run import (
    _prior,
    _read_g2o,
    batch_solve,
    max_position_difference,
    rms_position_difference,
    run_pose_graph,
    with_wrong_loop_closures,
)
from slam.datasets import load_landmark_dataset
from slam.errors import DatasetError
from tests.conftest import shared_data


def test_intel_incremental_isam2_reaches_the_batch_optimum() -> None:
    report = run_pose_graph(shared_data("posegraphs/INTEL.g2o"))
    print(f"\nINTEL: {report}")
    # Batch LM started from iSAM2's answer moves no pose by more than 5 cm: iSAM2 found the
    # optimum. (Batch LM from the file's initial values stalls at a far higher error.)
    assert report["incremental_vs_batch_max_m"] <= 0.05
    assert report["batch_from_incremental_error"] <= report["incremental_error"] * 1.01
    assert report["incremental_error"] < report["batch_from_file_error"]


def test_intel_with_five_percent_wrong_loop_closures_stays_near_the_clean_map() -> None:
    graph, initial = _read_g2o(shared_data("posegraphs/INTEL.g2o"))
    _prior(graph, initial)
    clean = batch_solve(with_wrong_loop_closures(graph, initial, 0.0,
                                                 np.random.default_rng(0)), initial)
    wrong = with_wrong_loop_closures(graph, initial, 0.05, np.random.default_rng(1))
    robust = batch_solve(wrong, initial)
    plain = batch_solve(with_wrong_loop_closures(graph, initial, 0.05,
                                                 np.random.default_rng(1), robust=False),
                        initial)
    rms, worst = rms_position_difference(robust, clean), max_position_difference(robust, clean)
    print(f"\nINTEL, 5 % wrong loop closures: robust RMS {rms:.3f} m, max {worst:.3f} m; "
          f"without the kernel RMS {rms_position_difference(plain, clean):.2f} m")
    # 0.1 m RMS / 0.5 m worst: a lab map stays usable; without the kernel it is metres off.
    assert rms <= 0.1 and worst <= 0.5
    assert rms_position_difference(plain, clean) > 10 * rms


@pytest.mark.parametrize(("text", "message"), [
    ("ODOMETRY 0 1 0.1 0 0 1e-4 0 0 1e-4 0 1e-4\nLANDMARK 5 9 1 1 0.1 0 0.1\n",
     "pose 5 is not reached"),
    ("ODOMETRY 0 1 0.1 0 0 1e-4 0 0 1e-4 0 1e-4\nODOMETRY 3 4 0.1 0 0 1e-4 0 0 1e-4 0 1e-4\n",
     "does not continue the chain"),
    ("ODOMETRY 0 1 0.1 0 zero 1e-4 0 0 1e-4 0 1e-4\n", ":1: malformed ODOMETRY"),
    ("ODOMETRY 0 1 0.1 0 0 -1 0 0 1e-4 0 1e-4\n", "not positive definite"),
    ("ODOMETRY 0 1 0.1 0 0 1e-4 0 0 1e-4 0 1e-4\nTREE 1 2\n", ":2: unknown line type"),
    ("# nothing\n", "no dataset lines"),
])
def test_broken_dataset_files_are_clear_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    from slam.dataset_run import run_dataset

    with pytest.raises(DatasetError, match=message):
        run_dataset(path)


def test_dataset_cli(tmp_path: Path) -> None:
    runner = CliRunner()
    missing = runner.invoke(app, ["slam", "dataset", str(tmp_path / "none.txt")])
    assert missing.exit_code == 2 and "cannot read dataset" in missing.output
    small = tmp_path / "small.txt"
    lines = [f"ODOMETRY {i} {i + 1} 0.5 0 0.05 1e-4 0 0 1e-4 0 1e-4" for i in range(20)]
    lines += [f"LANDMARK {i} 100 {3.0 - 0.4 * i} 1.0 0.01 0 0.01" for i in range(0, 8, 2)]
    small.write_text("\n".join(lines) + "\n")
    out = tmp_path / "r.json"
    result = runner.invoke(app, ["slam", "dataset", str(small), "--strip-associations",
                                 "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "adjusted_rand_index" in out.read_text()
    assert load_landmark_dataset(small).poses == 21


def test_victoria_park_association_against_the_files() -> None:
    """Real outdoor data: 6969 poses, 3640 tree sightings with the file's landmark ids
    stripped; our association must recover the file's. (The file's odometry covariance is
    scaled by 100: see ODOMETRY_COVARIANCE_SCALE.) Today: ARI 0.90, pairwise precision 0.95,
    recall 0.86, 187 landmarks for 151; the thresholds leave a little room below that."""
    from slam.dataset_run import associate_landmark_dataset

    report = associate_landmark_dataset(
        load_landmark_dataset(shared_data("gtsam/victoria_park.txt")))
    print(f"\nVictoria Park: {report}")
    assert report["adjusted_rand_index"] >= 0.85
    assert report["pairwise_precision"] >= 0.9 and report["pairwise_recall"] >= 0.8
    # Against the map optimised with the file's ids (started from ours): metres, over a
    # park some 250 m across, mostly from the trees we split.
    assert report["landmark_rmse_vs_file_m"] <= 6.0
