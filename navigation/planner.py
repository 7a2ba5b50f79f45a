"""Paths from the user to an approach point, in the configuration space: by default the
clearance-weighted grid path (``navigation.clearance``: a comfortable clearance wherever the
space allows), or one of OMPL's asymptotically optimal planners (BIT*, the paper's RRT*,
Informed RRT*), which minimise length alone.

Before planning, the start and the goal are checked, and whether they lie in one connected
free region (a flood fill, exact and instant): a planner left to time out could not tell
"no path exists" from "none found yet". The raw path is then pruned, keeping the clearance
it had (the paper's rule under a clearance test), and each turn in place is slid along the
path to where the held cane sweeps least.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from navigation.clearance import grid_path, place_turns, prune_keeping_clearance
from navigation.config import NavConfig, PlannerKind
from navigation.cspace import ConfigurationSpace
from navigation.prune import path_length

logger = logging.getLogger(__name__)
ou.setLogLevel(ou.LOG_WARN)

Point = NDArray[np.float64]


class NoPathReason(StrEnum):
    START_IN_COLLISION = "start in collision: the user stands too close to an obstacle"
    GOAL_IN_COLLISION = "goal in collision: the approach point is not free"
    GOAL_ENCLOSED = "goal enclosed: no free way leads from the user to it"
    NOT_FOUND = "no path found within the planning budget"


@dataclass
class PlanResult:
    found: bool
    reason: NoPathReason | None = None
    raw: list[Point] = field(default_factory=list)       # the planner's path (Fig. 3 orange)
    waypoints: list[Point] = field(default_factory=list)  # pruned (Fig. 3 cyan)
    tree: list[tuple[Point, Point]] = field(default_factory=list)  # Fig. 3's white tree
    plan_ms: float = 0.0
    iterations: int = 0

    @property
    def length_m(self) -> float:
        return path_length(self.waypoints) if self.waypoints else float("nan")


def state_space(cspace: ConfigurationSpace) -> ob.RealVectorStateSpace:
    """The plane, bounded by the grid, as an OMPL state space."""
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    min_x, min_y, max_x, max_y = cspace.grid.bounds()
    bounds.setLow(0, min_x)
    bounds.setHigh(0, max_x)
    bounds.setLow(1, min_y)
    bounds.setHigh(1, max_y)
    space.setBounds(bounds)
    return space


def _allocate(space: ob.RealVectorStateSpace, point: Point) -> ob.State:
    state = space.allocState()
    state[0] = float(point[0])
    state[1] = float(point[1])
    return state


def plan_path(cspace: ConfigurationSpace, start: Point, goal: Point,
              config: NavConfig | None = None, keep_tree: bool = True) -> PlanResult:
    """Plan from ``start`` to ``goal`` (x, y) with the configured OMPL planner."""
    config = config or NavConfig()
    began = time.perf_counter()
    start = np.asarray(start, dtype=np.float64)[:2]
    goal = np.asarray(goal, dtype=np.float64)[:2]
    if not cspace.is_free(*start):
        return PlanResult(False, NoPathReason.START_IN_COLLISION)
    if not cspace.is_free(*goal):
        return PlanResult(False, NoPathReason.GOAL_IN_COLLISION)
    component = cspace.component_of(*start)
    rows, cols = cspace.grid.cells(goal[None, :])
    if component is None or not component[rows[0], cols[0]]:
        return PlanResult(False, NoPathReason.GOAL_ENCLOSED,
                          plan_ms=(time.perf_counter() - began) * 1e3)
    comfortable = config.comfortable_clearance_m
    if config.planner is PlannerKind.CLEARANCE:
        search_tree: list[tuple[Point, Point]] | None = [] if keep_tree else None
        raw = grid_path(cspace, start, goal, comfortable, config.clearance_weight, search_tree)
        if raw is None:   # the flood fill above said it is connected: not expected
            return PlanResult(False, NoPathReason.NOT_FOUND,
                              plan_ms=(time.perf_counter() - began) * 1e3)
        return PlanResult(True, raw=raw, waypoints=_turns_placed(
            prune_keeping_clearance(raw, cspace, comfortable), raw, cspace, config),
            tree=search_tree or [], plan_ms=(time.perf_counter() - began) * 1e3)
    if cspace.segment_free(start, goal):
        # In plain sight: the straight line is the shortest path; no sampling needed.
        return PlanResult(True, raw=[start, goal], waypoints=[start, goal],
                          plan_ms=(time.perf_counter() - began) * 1e3)
    # OMPL logs an error when the seed is set again in one process, yet a planner built after
    # it still reproduces (shared/STACK_NOTES.md): silence that one message.
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(max(1, config.seed))
    ou.setLogLevel(ou.LOG_WARN)
    space = state_space(cspace)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda state: cspace.is_free(state[0], state[1]))
    info = setup.getSpaceInformation()
    # Motions are checked at a quarter cell, as a fraction of the space's extent.
    info.setStateValidityCheckingResolution(cspace.segment_step / space.getMaximumExtent())
    setup.setStartAndGoalStates(_allocate(space, start), _allocate(space, goal),
                                cspace.grid.resolution / 2)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    planner = _make_planner(config.planner, info)
    setup.setPlanner(planner)
    if config.max_iterations is not None and hasattr(planner, "numIterations"):
        limit = config.max_iterations
        condition = ob.PlannerTerminationCondition(lambda: planner.numIterations() >= limit)
        setup.solve(condition)
    else:
        setup.solve(config.time_budget_s)
    iterations = int(planner.numIterations()) if hasattr(planner, "numIterations") else 0
    if not setup.haveExactSolutionPath():  # bool(status) is True for approximate paths
        del setup  # as below: else nanobind reports the planner's objects leaked at exit
        return PlanResult(False, NoPathReason.NOT_FOUND, iterations=iterations,
                          plan_ms=(time.perf_counter() - began) * 1e3)
    raw = [np.array([s[0], s[1]]) for s in setup.getSolutionPath().getStates()]
    raw[0], raw[-1] = start, goal
    waypoints = _turns_placed(prune_keeping_clearance(raw, cspace, comfortable), raw, cspace,
                              config)
    tree: list[tuple[Point, Point]] = []
    if keep_tree:
        data = ob.PlannerData(info)
        setup.getPlannerData(data)
        vertices = [np.array([data.getVertex(i).getState()[0], data.getVertex(i).getState()[1]])
                    for i in range(data.numVertices())]
        for i in range(data.numVertices()):
            tree.extend((vertices[i], vertices[j]) for j in data.getEdges(i))
    elapsed = (time.perf_counter() - began) * 1e3
    del setup  # nanobind: release the planner before the states it refers to
    return PlanResult(True, raw=raw, waypoints=waypoints, tree=tree, plan_ms=elapsed,
                      iterations=iterations)


def _turns_placed(waypoints: list[Point], raw: list[Point], cspace: ConfigurationSpace,
                  config: NavConfig) -> list[Point]:
    """The turns in place moved to where the held cane sweeps least (``place_turns``)."""
    return place_turns(waypoints, raw, cspace, config.comfortable_clearance_m,
                       config.turn_sweep_reach_m, config.turn_slide_m,
                       config.walk_sweep_half_angle_deg)


def _make_planner(kind: PlannerKind, info: ob.SpaceInformation) -> ob.Planner:
    if kind is PlannerKind.INFORMED_RRT_STAR:
        return og.InformedRRTstar(info)
    if kind is PlannerKind.BIT_STAR:
        return og.BITstar(info)
    return og.RRTstar(info)
