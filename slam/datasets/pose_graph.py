"""Pose graphs (INTEL, M3500) through iSAM2, batch Levenberg–Marquardt and the robust back end.

Incremental iSAM2 against batch LM; with wrong loop closures injected
(``with_wrong_loop_closures``), the robust back end (``robust_solve``: each loop closure
gated against the iSAM2 estimate and its marginals before it enters, Cauchy kernels, and the
closures the finished map cannot honour removed) against the clean solution.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gtsam
import numpy as np

from slam.errors import DatasetError
from slam.landmarks.config import PRIOR_XY_SIGMA_M, PRIOR_YAW_SIGMA_RAD

log = logging.getLogger(__name__)

# A pose graph's loop closure enters iSAM2 only if the current estimate can explain it: χ² of
# its error under its own noise plus both poses' marginals (3 dof, 0.999 quantile). The
# finished map is then checked with the closure's own noise alone, the same quantile.
LOOP_GATE_CHI2 = 16.27


def _read_g2o(path: Path) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
    try:
        graph, initial = gtsam.readG2o(str(path), False)
    except RuntimeError as exc:
        raise DatasetError(f"cannot read g2o file {path}: {exc}") from None
    if initial.size() == 0:
        raise DatasetError(f"{path}: no VERTEX_SE2 lines")
    return graph, initial


def _prior(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values) -> None:
    noise = gtsam.noiseModel.Diagonal.Sigmas(
        np.array([PRIOR_XY_SIGMA_M, PRIOR_XY_SIGMA_M, PRIOR_YAW_SIGMA_RAD]))
    graph.add(gtsam.PriorFactorPose2(0, initial.atPose2(0), noise))


def batch_solve(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values) -> gtsam.Values:
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(200)
    params.setLinearSolverType("MULTIFRONTAL_QR")  # see incremental_solve: INTEL needs QR
    return gtsam.LevenbergMarquardtOptimizer(graph, initial, params).optimize()


def _by_newest_key(graph: gtsam.NonlinearFactorGraph
                   ) -> tuple[dict[int, list[tuple[int, gtsam.NonlinearFactor]]],
                              dict[int, gtsam.Pose2]]:
    """The factors (with their index) grouped by their newest pose key — when a live run
    would add them — and the odometry increment that reaches each pose."""
    by_newest: dict[int, list[tuple[int, gtsam.NonlinearFactor]]] = {}
    odometry: dict[int, gtsam.Pose2] = {}
    for i in range(graph.size()):
        factor = graph.at(i)
        keys = [int(k) for k in factor.keys()]  # noqa: SIM118 - a gtsam KeyVector
        by_newest.setdefault(max(keys), []).append((i, factor))
        if len(keys) == 2 and keys[1] == keys[0] + 1 and isinstance(
                factor, gtsam.BetweenFactorPose2):
            odometry[keys[1]] = factor.measured()
    return by_newest, odometry


def incremental_solve(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values
                      ) -> tuple[gtsam.Values, list[float]]:
    """iSAM2, one pose per step: each pose with every factor whose newest key it is, its
    value dead-reckoned from the previous estimate through its odometry edge."""
    grouped, odometry = _by_newest_key(graph)
    by_newest = {key: [factor for _, factor in factors] for key, factors in grouped.items()}
    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(0.01)
    # INTEL's information matrices are nearly singular in x-y (determinant ~1e-6 of their
    # scale): Cholesky declares the system indeterminate, QR solves it.
    params.setFactorization("QR")
    isam = gtsam.ISAM2(params)
    times = []
    guesses: dict[int, gtsam.Pose2] = {}   # poses not yet constrained by any factor
    estimated: dict[int, gtsam.Pose2] = {}
    for key in _pose_keys(initial):
        source = estimated.get(key - 1)
        guesses[key] = source.compose(odometry[key]) if source is not None and key in odometry \
            else initial.atPose2(key)
        factors = gtsam.NonlinearFactorGraph()
        for factor in by_newest.get(key, []):
            factors.push_back(factor)
        if factors.size() == 0:
            continue   # held back until a factor reaches it (iSAM2 needs it constrained)
        values = gtsam.Values()
        for needed in {int(k) for f in by_newest[key] for k in f.keys()}:  # noqa: SIM118
            if needed in guesses:
                values.insert(needed, guesses.pop(needed))
        begin = time.perf_counter()
        isam.update(factors, values)
        times.append((time.perf_counter() - begin) * 1e3)
        estimated[key] = isam.calculateEstimatePose2(key)
    return isam.calculateEstimate(), times


@dataclass
class RobustSolution:
    values: gtsam.Values
    loops: int        # loop closures in the graph
    gated_out: int    # refused on arrival
    pruned: int       # accepted, then found impossible in the finished map
    kept: set[int]    # indices (in the graph) of the loop closures in the solution


def robust_solve(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values) -> RobustSolution:
    """The robust back end for pose graphs whose loop closures may be wrong.

    Poses arrive in order, as in a live run. Each pose enters iSAM2 with its odometry; its
    loop closures then face a χ² gate: the error of the closure at the current estimate,
    under the closure's noise and both poses' marginals (carried to one frame). A wrong
    closure between two random poses is metres and radians off what the map already knows;
    a true one is within its uncertainty. Robust kernels on the closures let a wrong one
    that slips through pull only weakly, and once every pose is in, each accepted closure is
    checked against the finished map with its own noise alone: those it cannot honour are
    removed and the map re-solved (batch LM from the incremental answer).
    """
    by_newest, odometry = _by_newest_key(graph)
    loops = sum(_is_loop(graph.at(i)) for i in range(graph.size()))
    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(0.01)
    params.setFactorization("QR")   # see incremental_solve
    isam = gtsam.ISAM2(params)
    kept: set[int] = set()
    gated_out = 0
    previous: gtsam.Pose2 | None = None
    for key in _pose_keys(initial):
        arriving = by_newest.get(key, [])
        chain = gtsam.NonlinearFactorGraph()
        for _, factor in arriving:
            if not _is_loop(factor):
                chain.push_back(factor)
        values = gtsam.Values()
        values.insert(key, previous.compose(odometry[key])
                      if previous is not None and key in odometry else initial.atPose2(key))
        isam.update(chain, values)
        closures = gtsam.NonlinearFactorGraph()
        here = isam.calculateEstimatePose2(key)
        here_cov: np.ndarray | None = None
        for index, factor in arriving:
            if not _is_loop(factor):
                continue
            if here_cov is None:
                here_cov = isam.marginalCovariance(key)
            first, second = (int(k) for k in factor.keys())  # noqa: SIM118
            other = first if second == key else second
            poses = {key: here, other: isam.calculateEstimatePose2(other)}
            covariances = {key: here_cov, other: isam.marginalCovariance(other)}
            between: gtsam.BetweenFactorPose2 = factor  # type: ignore[assignment]
            if _closure_chi2(between, poses[first], poses[second], covariances[first],
                             covariances[second]) <= LOOP_GATE_CHI2:
                closures.push_back(factor)
                kept.add(index)
            else:
                gated_out += 1
        if closures.size():
            isam.update(closures, gtsam.Values())
        previous = isam.calculateEstimatePose2(key)
    values = isam.calculateEstimate()
    pruned = 0
    for _ in range(3):
        impossible = {i for i in kept if _own_chi2(graph.at(i), values) > LOOP_GATE_CHI2}
        if not impossible:
            break
        kept -= impossible
        pruned += len(impossible)
        remaining = gtsam.NonlinearFactorGraph()
        for i in range(graph.size()):
            if not _is_loop(graph.at(i)) or i in kept:
                remaining.push_back(graph.at(i))
        values = batch_solve(remaining, values)
    log.info("robust solve: %d of %d loop closures refused on arrival, %d removed after",
             gated_out, loops, pruned)
    return RobustSolution(values, loops, gated_out, pruned, kept)


def _base_noise(factor: gtsam.BetweenFactorPose2) -> gtsam.noiseModel.Gaussian:
    noise = factor.noiseModel()
    base = noise.noise() if isinstance(noise, gtsam.noiseModel.Robust) else noise
    if not isinstance(base, gtsam.noiseModel.Gaussian):
        raise DatasetError(f"a loop closure with a {type(base).__name__} noise model")
    return base


def _closure_chi2(factor: gtsam.BetweenFactorPose2, first_pose: gtsam.Pose2,
                  second_pose: gtsam.Pose2, first_cov: np.ndarray, second_cov: np.ndarray
                  ) -> float:
    """χ² of a closure at the estimate: its noise plus both poses' marginals (each in its
    own frame; the first carried into the second's through the relative pose's adjoint;
    their correlation ignored, which widens the gate)."""
    relative = first_pose.between(second_pose)
    error = gtsam.Pose2.Logmap(factor.measured().between(relative))
    inverse_r = np.linalg.inv(_base_noise(factor).R())
    adjoint = relative.inverse().AdjointMap()
    covariance = inverse_r @ inverse_r.T + adjoint @ first_cov @ adjoint.T + second_cov
    return float(error @ np.linalg.solve(covariance, error))


def _own_chi2(factor: gtsam.NonlinearFactor, values: gtsam.Values) -> float:
    """χ² of a closure's error in a solved map under its own noise (no kernel)."""
    between: gtsam.BetweenFactorPose2 = factor  # type: ignore[assignment]
    first, second = (int(k) for k in factor.keys())  # noqa: SIM118
    relative = values.atPose2(first).between(values.atPose2(second))
    whitened = _base_noise(between).whiten(
        gtsam.Pose2.Logmap(between.measured().between(relative)))
    return float(whitened @ whitened)


def max_position_difference(a: gtsam.Values, b: gtsam.Values) -> float:
    keys = _pose_keys(a)
    return float(max(np.hypot(a.atPose2(k).x() - b.atPose2(k).x(),
                              a.atPose2(k).y() - b.atPose2(k).y()) for k in keys))


def rms_position_difference(a: gtsam.Values, b: gtsam.Values) -> float:
    d2 = [(a.atPose2(k).x() - b.atPose2(k).x()) ** 2 + (a.atPose2(k).y() - b.atPose2(k).y()) ** 2
          for k in _pose_keys(a)]
    return float(math.sqrt(np.mean(d2)))


def replaced_closures(original: gtsam.NonlinearFactorGraph,
                      corrupted: gtsam.NonlinearFactorGraph) -> set[int]:
    """Indices of the loop closures that ``with_wrong_loop_closures`` replaced (other keys or
    another measurement; the kernels it puts on every closure do not count)."""
    out = set()
    for i in range(original.size()):
        a, b = original.at(i), corrupted.at(i)
        if list(a.keys()) != list(b.keys()):
            out.add(i)
        elif isinstance(a, gtsam.BetweenFactorPose2):
            replacement: gtsam.BetweenFactorPose2 = b  # type: ignore[assignment]
            if not a.measured().equals(replacement.measured(), 1e-9):
                out.add(i)
    return out


def with_wrong_loop_closures(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values,
                             share: float, rng: np.random.Generator, robust: bool = True,
                             cauchy_k: float = 1.0) -> gtsam.NonlinearFactorGraph:
    """The graph with ``share`` of its loop closures replaced by wrong ones (random pose
    pairs, random relative poses, confident noise); with ``robust``, every loop closure, true
    or wrong, gets a Cauchy kernel (the back end cannot tell them apart)."""
    keys = _pose_keys(initial)
    loops = [i for i in range(graph.size()) if _is_loop(graph.at(i))]
    replaced = set(rng.choice(loops, size=round(share * len(loops)), replace=False).tolist())
    wrong_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.1, 0.1, 0.05]))
    out = gtsam.NonlinearFactorGraph()
    for i in range(graph.size()):
        factor = graph.at(i)
        if i in replaced:
            first, second = (int(k) for k in rng.choice(keys, size=2, replace=False))
            measured = gtsam.Pose2(rng.uniform(-10, 10), rng.uniform(-10, 10),
                                   rng.uniform(-math.pi, math.pi))
            factor = gtsam.BetweenFactorPose2(first, second, measured, wrong_noise)
        if robust and (i in replaced or _is_loop(factor)):
            first, second = (int(k) for k in factor.keys())  # noqa: SIM118
            kernel = gtsam.noiseModel.mEstimator.Cauchy.Create(cauchy_k)
            between: gtsam.BetweenFactorPose2 = factor  # type: ignore[assignment]
            factor = gtsam.BetweenFactorPose2(
                first, second, between.measured(),
                gtsam.noiseModel.Robust.Create(kernel, between.noiseModel()))
        out.push_back(factor)
    return out


@dataclass(frozen=True)
class WrongClosureTrial:
    """A pose graph with a share of its loop closures made wrong, solved robustly, against
    the clean solution (the same cost without the wrong ones: the difference is what they
    do)."""

    loops: int            # loop closures in the graph
    wrong: int            # of them replaced by wrong ones
    rms_m: float          # robust solution against the clean one
    worst_m: float
    refused: int          # gated out on arrival
    removed: int          # accepted, then removed against the finished map
    wrong_kept: int
    true_lost: int
    robust_s: float
    plain_rms_m: float | None   # kernels alone, no gates (when asked for)


def wrong_closure_trial(path: Path, share: float, plain: bool = False) -> WrongClosureTrial:
    """``share`` of the g2o file's loop closures replaced (seed 1), solved by
    :func:`robust_solve`; with ``plain``, also by iSAM2 with the kernels alone."""
    graph, initial = _read_g2o(path)
    _prior(graph, initial)
    clean, _ = incremental_solve(graph, initial)
    clean = batch_solve(with_wrong_loop_closures(graph, initial, 0.0, np.random.default_rng(0)),
                        clean)
    wrong = with_wrong_loop_closures(graph, initial, share, np.random.default_rng(1))
    replaced = replaced_closures(graph, wrong)
    begin = time.perf_counter()
    solution = robust_solve(wrong, initial)
    robust_s = time.perf_counter() - begin
    plain_rms = None
    if plain:
        kernels_only, _ = incremental_solve(with_wrong_loop_closures(
            graph, initial, share, np.random.default_rng(1), robust=False), initial)
        plain_rms = rms_position_difference(kernels_only, clean)
    return WrongClosureTrial(
        loops=solution.loops, wrong=len(replaced),
        rms_m=rms_position_difference(solution.values, clean),
        worst_m=max_position_difference(solution.values, clean),
        refused=solution.gated_out, removed=solution.pruned,
        wrong_kept=len(solution.kept & replaced),
        true_lost=solution.loops - len(replaced) - len(solution.kept - replaced),
        robust_s=robust_s, plain_rms_m=plain_rms)


def _is_loop(factor: gtsam.NonlinearFactor) -> bool:
    keys = list(factor.keys())
    return len(keys) == 2 and abs(int(keys[1]) - int(keys[0])) != 1


def _pose_keys(values: gtsam.Values) -> list[int]:
    return sorted(int(k) for k in values.keys())  # noqa: SIM118 - gtsam.Values, not a dict


def run_pose_graph(path: Path) -> dict[str, Any]:
    graph, initial = _read_g2o(path)
    _prior(graph, initial)
    begin = time.perf_counter()
    batch = batch_solve(graph, initial)
    batch_s = time.perf_counter() - begin
    incremental, times = incremental_solve(graph, initial)
    # Batch LM from the file's initial values can stall in a local minimum (INTEL does);
    # LM started from iSAM2's answer tells whether iSAM2 reached the batch optimum.
    refined = batch_solve(graph, incremental)
    return {"dataset": str(path), "poses": int(initial.size()), "factors": int(graph.size()),
            "batch_from_file_error": float(graph.error(batch)),
            "incremental_error": float(graph.error(incremental)),
            "batch_from_incremental_error": float(graph.error(refined)),
            "incremental_vs_batch_max_m": max_position_difference(incremental, refined),
            "incremental_vs_batch_rms_m": rms_position_difference(incremental, refined),
            "batch_s": batch_s, "isam2_step_ms_p50": float(np.median(times)),
            "isam2_step_ms_p99": float(np.percentile(times, 99))}
