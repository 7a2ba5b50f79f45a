"""Our backend on the real datasets (Victoria Park, INTEL; M3500 in
experiments/bench/bench_wrong_closures.py) and on broken dataset files."""

from __future__ import annotations

from pathlib import Path

import pytest

from slam.datasets.loaders import load_landmark_dataset
from slam.datasets.pose_graph import run_pose_graph, wrong_closure_trial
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
    # Against the clean solution: the same cost (Cauchy kernels on the closures) without the
    # wrong ones, so the difference is what the wrong closures do.
    trial = wrong_closure_trial(shared_data(f"posegraphs/{name}.g2o"), 0.05,
                                plain=against_plain)
    rms, worst = trial.rms_m, trial.worst_m
    print(f"\n{name}, {trial.wrong} of {trial.loops} loop closures wrong: robust RMS "
          f"{rms:.3f} m, max {worst:.3f} m ({trial.refused} refused, {trial.removed} "
          f"removed after; {trial.wrong_kept} wrong kept, {trial.true_lost} true lost)")
    assert rms <= rms_m and worst <= worst_m
    assert trial.wrong_kept == 0
    # A true closure may be refused when the estimate is poor at its arrival (INTEL's
    # nearly singular noise models make a few look impossible): at most 2 %.
    assert trial.true_lost <= 0.02 * trial.loops
    if against_plain:
        assert trial.plain_rms_m is not None
        print(f"without the kernel and the gates RMS {trial.plain_rms_m:.2f} m")
        assert trial.plain_rms_m > 10 * rms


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
    scaled by 100: see ODOMETRY_COVARIANCE_SCALE.) Today: ARI 0.971, pairwise precision
    0.970, recall 0.972, 160 landmarks for 151, 4.9 m against the file's map; the thresholds
    leave room below that (the landmark count moves by tens with the loop's match σ)."""
    from slam.datasets.landmark_run import associate_landmark_dataset

    report = associate_landmark_dataset(
        load_landmark_dataset(shared_data("gtsam/victoria_park.txt")))
    print(f"\nVictoria Park: {report}")
    assert report["adjusted_rand_index"] >= 0.93
    assert report["pairwise_precision"] >= 0.93 and report["pairwise_recall"] >= 0.9
    assert report["our_landmarks"] <= 200
    # Against the map optimised with the file's ids (started from ours): metres, over a
    # park some 250 m across, mostly from the trees we split.
    assert report["landmark_rmse_vs_file_m"] <= 6.0
