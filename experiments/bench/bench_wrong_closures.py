"""Benchmark: the robust pose-graph back end against 5 % wrong loop closures, on the real
INTEL lab (1,228 poses) and on M3500 (3,500 poses of a simulated Manhattan-world walk).

For each graph: the clean solution (the same cost without the wrong closures), the robust
solve's RMS and worst position difference from it, the closures refused on arrival and
removed after, the wrong ones kept and the true ones lost, and the time, beside plain iSAM2
with Cauchy kernels only (the baseline; on M3500 it ends metres off and takes ~50 s, so it
runs only with ``--plain``). The unit tests hold INTEL to 10 cm RMS and 50 cm worst; M3500
is the same test at three times the size (2 min here), so it lives here.

    .venv/bin/python experiments/bench/bench_wrong_closures.py [--graphs INTEL M3500] [--plain]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slam.datasets.pose_graph import wrong_closure_trial

POSE_GRAPHS = Path(__file__).resolve().parents[3] / "shared" / "data" / "posegraphs"
WRONG_SHARE = 0.05


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graphs", nargs="+", default=["INTEL", "M3500"])
    parser.add_argument("--plain", action="store_true",
                        help="also solve each corrupted graph with the kernels alone")
    args = parser.parse_args()
    for name in args.graphs:
        trial = wrong_closure_trial(POSE_GRAPHS / f"{name}.g2o", WRONG_SHARE, plain=args.plain)
        print(f"{name}: {trial.wrong} of {trial.loops} loop closures wrong; robust RMS "
              f"{trial.rms_m:.3f} m, max {trial.worst_m:.3f} m, {trial.refused} refused, "
              f"{trial.removed} removed after, {trial.wrong_kept} wrong kept, "
              f"{trial.true_lost} true lost, {trial.robust_s:.1f} s")
        if trial.plain_rms_m is not None:
            print(f"{name}: kernels and gates off, RMS {trial.plain_rms_m:.2f} m")


if __name__ == "__main__":
    main()
