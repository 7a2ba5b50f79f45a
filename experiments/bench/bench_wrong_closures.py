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
import time
from pathlib import Path

import numpy as np

from slam.datasets.pose_graph import (
    _prior,
    _read_g2o,
    batch_solve,
    incremental_solve,
    max_position_difference,
    replaced_closures,
    rms_position_difference,
    robust_solve,
    with_wrong_loop_closures,
)

POSE_GRAPHS = Path(__file__).resolve().parents[3] / "shared" / "data" / "posegraphs"
WRONG_SHARE = 0.05



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--graphs", nargs="+", default=["INTEL", "M3500"])
    parser.add_argument("--plain", action="store_true",
                        help="also solve each corrupted graph with the kernels alone")
    args = parser.parse_args()
    for name in args.graphs:
        graph, initial = _read_g2o(POSE_GRAPHS / f"{name}.g2o")
        _prior(graph, initial)
        clean, _ = incremental_solve(graph, initial)
        clean = batch_solve(with_wrong_loop_closures(graph, initial, 0.0,
                                                     np.random.default_rng(0)), clean)
        wrong = with_wrong_loop_closures(graph, initial, WRONG_SHARE, np.random.default_rng(1))
        replaced = replaced_closures(graph, wrong)
        begin = time.perf_counter()
        solution = robust_solve(wrong, initial)
        robust_s = time.perf_counter() - begin
        wrong_kept = len(solution.kept & replaced)
        true_lost = solution.loops - len(replaced) - len(solution.kept - replaced)
        print(f"{name}: {len(replaced)} of {solution.loops} loop closures wrong; robust RMS "
              f"{rms_position_difference(solution.values, clean):.3f} m, max "
              f"{max_position_difference(solution.values, clean):.3f} m, "
              f"{solution.gated_out} refused, {solution.pruned} removed after, "
              f"{wrong_kept} wrong kept, {true_lost} true lost, {robust_s:.1f} s")
        if args.plain:
            begin = time.perf_counter()
            plain, _ = incremental_solve(with_wrong_loop_closures(
                graph, initial, WRONG_SHARE, np.random.default_rng(1), robust=False), initial)
            print(f"{name}: kernels and gates off, RMS "
                  f"{rms_position_difference(plain, clean):.2f} m, "
                  f"{time.perf_counter() - begin:.1f} s")


if __name__ == "__main__":
    main()
