"""Our backend on the real datasets (Victoria Park, INTEL; M3500 in
experiments/bench/bench_wrong_closures.py) and on broken dataset files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.datasets.loaders import load_landmark_dataset
from slam.datasets.pose_graph import (
    _prior,
    _read_g2o,
    batch_solve,
    incremental_solve,
    max_position_difference,
    replaced_closures,
    rms_position_difference,
    robust_solve,
    run_pose_graph,
    with_wrong_loop_closures,
)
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


@pytest.mark.parametrize(("name", "rms_m", "worst_m", "against_plain"), [
    # INTEL, a 1228-pose lab: 10 cm RMS, 50 cm worst keeps the map usable to walk. Here the
    # same corrupted graph is also solved without kernels and gates, to show what they buy.
    # (M3500, three times the size, is the same check in
    # experiments/bench/bench_wrong_closures.py: 2 min, too long for the suite.)
    ("INTEL", 0.10, 0.5, True),
])
def test_five_percent_wrong_loop_closures_stay_near_the_clean_map(
        name: str, rms_m: float, worst_m: float, against_plain: bool) -> None:
    graph, initial = _read_g2o(shared_data(f"posegraphs/{name}.g2o"))
    _prior(graph, initial)
    # The clean solution: the same cost (Cauchy kernels on the closures) without the wrong
    # ones, so the difference is what the wrong closures do.
    clean, _ = incremental_solve(graph, initial)
    clean = batch_solve(with_wrong_loop_closures(graph, initial, 0.0, np.random.default_rng(0)),
                        clean)
    wrong = with_wrong_loop_closures(graph, initial, 0.05, np.random.default_rng(1))
    replaced = replaced_closures(graph, wrong)
    solution = robust_solve(wrong, initial)
    rms = rms_position_difference(solution.values, clean)
    worst = max_position_difference(solution.values, clean)
    wrong_kept = len(solution.kept & replaced)
    true_lost = solution.loops - len(replaced) - len(solution.kept - replaced)
    print(f"\n{name}, {len(replaced)} of {solution.loops} loop closures wrong: robust RMS "
          f"{rms:.3f} m, max {worst:.3f} m ({solution.gated_out} refused, {solution.pruned} "
          f"removed after; {wrong_kept} wrong kept, {true_lost} true lost)")
    assert rms <= rms_m and worst <= worst_m
    assert wrong_kept == 0
    # A true closure may be refused when the estimate is poor at its arrival (INTEL's
    # nearly singular noise models make a few look impossible): at most 2 %.
    assert true_lost <= 0.02 * solution.loops
    if against_plain:
        plain, _ = incremental_solve(with_wrong_loop_closures(graph, initial, 0.05,
                                                              np.random.default_rng(1),
                                                              robust=False), initial)
        plain_rms = rms_position_difference(plain, clean)
        print(f"without the kernel and the gates RMS {plain_rms:.2f} m")
        assert plain_rms > 10 * rms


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
    from slam.datasets.run import run_dataset

    with pytest.raises(DatasetError, match=message):
        run_dataset(path)


def test_victoria_park_association_against_the_files() -> None:
    """Real outdoor data: 6969 poses, 3640 tree sightings with the file's landmark ids
    stripped; our association must recover the file's. (The file's odometry covariance is
    scaled by 100: see ODOMETRY_COVARIANCE_SCALE.) Today: ARI 0.90, pairwise precision 0.95,
    recall 0.86, 187 landmarks for 151; the thresholds leave a little room below that."""
    from slam.datasets.landmark_run import associate_landmark_dataset

    report = associate_landmark_dataset(
        load_landmark_dataset(shared_data("gtsam/victoria_park.txt")))
    print(f"\nVictoria Park: {report}")
    assert report["adjusted_rand_index"] >= 0.85
    assert report["pairwise_precision"] >= 0.9 and report["pairwise_recall"] >= 0.8
    # Against the map optimised with the file's ids (started from ours): metres, over a
    # park some 250 m across, mostly from the trees we split.
    assert report["landmark_rmse_vs_file_m"] <= 6.0
