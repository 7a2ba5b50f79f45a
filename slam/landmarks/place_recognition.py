"""Keyframe place recognition: when the estimate brings the camera back near an old keyframe
(or as near as the odometry's drift since allows), the two keyframe clouds are registered
(``registration``, on the worker of ``registration_worker``), the match is checked against
what the drift can explain and verified against the other matches of the revisit
(``loop_verification``), and enters the graph as a robust between-factor.

The registrations run off the frame loop: a keyframe asks for its few, and their answers are
taken at the first keyframe ``result_latency_s`` later in the walk's own time (the frames'
stamps) — a fixed latency rather than "whenever the worker is done", so that a walk gives the
same map in every run and on any machine (the loop waits only if the worker is later).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import between_pose2
from slam.landmarks.config import PlaceRecognitionConfig
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.landmark_map import SlamStats
from slam.landmarks.loop_verification import PlaceMatch, Tolerance, verified
from slam.landmarks.planar import Pose2
from slam.landmarks.registration import SearchWindow
from slam.landmarks.registration_worker import RegistrationRequest, make_worker

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _OpenRequest:
    request: RegistrationRequest
    due_t: float      # the walk's time from which its answer is taken


class PlaceRecognizer:
    """Keeps the keyframes' clouds and, at each keyframe, asks for the newest to be
    registered to the nearest old ones; adds the answers the drift allows and that agree
    with each other (or with the estimate) as Cauchy-robust between-factors. ``close`` (or
    ``ObjectSlam.finish``) ends the worker."""

    def __init__(self, config: PlaceRecognitionConfig, chain: KeyframeChain,
                 stats: SlamStats) -> None:
        self.config = config
        self.chain = chain
        self.graph = chain.graph
        self.stats = stats
        self._clouds: dict[int, NDArray[np.float32]] = {}
        self._worker = make_worker(config)
        self._open: deque[_OpenRequest] = deque()
        self._next_request = 0
        self._pending: list[PlaceMatch] = []
        self._last_registration = -(10**9)
        self._last_far_search = -(10**9)

    def add(self, keyframe: int, cloud: NDArray[np.float32]) -> None:
        self._clouds[keyframe] = cloud

    def recognise(self) -> bool:
        """At the newest keyframe: take the answers due, ask for new registrations; True when
        matches entered the graph (and were solved)."""
        keyframe = self.graph.keyframes - 1
        if keyframe >= self.config.min_age_keyframes // 2:
            self._worker.start()    # a child takes a second to start: before it is needed
        self._ask(keyframe)
        now = self.chain.times[keyframe]
        return self._take_answers(lambda request: request.due_t <= now)

    def drain(self) -> bool:
        """At the end of a walk: search the last views as far as the drift allows
        (``final_search_keyframes``), then take every open registration's answer (waiting
        for them)."""
        self._search_last_views()
        return self._take_answers(lambda request: True)

    def close(self) -> None:
        self._worker.close()
        self._open.clear()

    # --- asking ----------------------------------------------------------------------------
    def _ask(self, keyframe: int) -> None:
        config = self.config
        if keyframe not in self._clouds or \
                keyframe - self._last_registration < config.registration_spacing_keyframes:
            return
        room = config.max_open_registrations - len(self._open)
        if room <= 0:
            return
        self._pending = [m for m in self._pending
                         if keyframe - m.new <= config.consistency_window_keyframes]
        far_search = bool(self._pending) or \
            keyframe - self._last_far_search >= config.far_search_spacing_keyframes
        nearby, far = self._candidates(keyframe, far_search)
        if not nearby and far:
            # A registration costs a few hundred ms: views only the drift makes near are
            # tried every ``far_search_spacing_keyframes``, and every keyframe while a match
            # waits for the one that confirms it.
            nearby = far
            self._last_far_search = keyframe
        for old in nearby[:min(config.place_candidates, room)]:
            self._submit(old, keyframe)

    def _search_last_views(self) -> None:
        """The walk's last ``final_search_keyframes`` views, each registered to its nearest
        old views, or, with none near, to the nearest the drift allows. During the walk the
        far search runs only every ``far_search_spacing_keyframes``: a revisit in the last
        few keyframes got one far search and no second, confirming match (the 4-rooms
        floor's layout 0 came back to its start in its last five keyframes)."""
        config = self.config
        last = self.graph.keyframes - 1
        asked = {(o.request.old, o.request.new) for o in self._open}
        for keyframe in range(max(0, last - config.final_search_keyframes + 1), last + 1):
            if keyframe not in self._clouds:
                continue
            nearby, far = self._candidates(keyframe, far_search=True)
            for old in (nearby or far)[:config.place_candidates]:
                if (old, keyframe) not in asked:
                    self._submit(old, keyframe)

    def _candidates(self, keyframe: int, far_search: bool) -> tuple[list[int], list[int]]:
        """The old views near the keyframe's by the estimate, and (with ``far_search``)
        those only the drift since makes near; each nearest first."""
        config = self.config
        here = self.graph.pose(keyframe)
        nearby: list[tuple[float, int]] = []
        far: list[tuple[float, int]] = []
        shift_var, yaw_var = self.chain.drift_to(keyframe) if far_search else (None, None)
        for index in self._clouds:
            if keyframe - index < config.min_age_keyframes:
                continue
            step = between_pose2(self.graph.pose(index), here)
            # Near, and facing about the same way: the two views must overlap — as far as
            # the estimate can tell, which the odometry's drift since blurs (after a long
            # walk the old place may be metres from where the estimate has it: its 3σ, up
            # to ``max_search_radius_m``). The closest views first, a turn counting as a
            # walk of ``view_turn_m`` per radian (views from one spot in a scan differ only
            # by their heading).
            distance = math.hypot(step[0], step[1])
            turned = abs(math.degrees(step[2]))
            if distance <= config.cloud_search_radius_m and turned < config.max_view_turn_deg:
                nearby.append((distance + config.view_turn_m * abs(step[2]), index))
            elif shift_var is not None and yaw_var is not None and distance <= min(
                    max(config.cloud_search_radius_m, 3 * math.sqrt(shift_var[index])),
                    config.max_search_radius_m) and turned < min(
                    config.max_view_turn_deg + 3 * math.degrees(math.sqrt(yaw_var[index])),
                    180.0):
                far.append((distance + config.view_turn_m * abs(step[2]), index))
        return [i for _, i in sorted(nearby)], [i for _, i in sorted(far)]

    def _submit(self, old: int, keyframe: int) -> None:
        window = self._window(old, keyframe)
        request = RegistrationRequest(self._next_request, old, keyframe,
                                      between_pose2(self.graph.pose(old),
                                                    self.graph.pose(keyframe)),
                                      seed=keyframe, window=window)
        self._next_request += 1
        log.debug("registering %d → %d within %.2f m, %.1f° of the estimate", old,
                  keyframe, window.xy_m, math.degrees(window.yaw_rad))
        self._worker.submit(request, {old: self._clouds[old],
                                      keyframe: self._clouds[keyframe]})
        self._open.append(_OpenRequest(
            request, self.chain.times[keyframe] + self.config.result_latency_s))
        self.stats.place_registrations += 1

    # --- the answers -----------------------------------------------------------------------
    def _take_answers(self, due: Callable[[_OpenRequest], bool]) -> bool:
        config = self.config
        answered = False
        while self._open and due(self._open[0]):
            request = self._open.popleft().request
            started = time.perf_counter()
            registration = self._worker.result(request.id)
            self.stats.place_wait_s += time.perf_counter() - started
            answered = True
            if registration is None:
                log.debug("no place match %d → %d", request.old, request.new)
                continue
            if self._gated(request, registration.delta):
                self._pending.append(PlaceMatch(request.old, request.new, registration.delta,
                                                registration.fitness, registration.rmse_m))
        if not answered:
            return False
        tolerance = Tolerance(config.consistency_xy_m, config.consistency_yaw_rad)
        accepted = verified(self._pending, self.graph.pose, tolerance,
                            config.min_consistent_matches)
        if not accepted:
            return False
        for match in accepted:
            self.graph.add_pose_constraint(match.old, match.new, match.delta,
                                           (config.sigma_xy_m, config.sigma_xy_m,
                                            config.sigma_yaw_rad), config.cauchy_k)
            log.info("place recognised: keyframe %d ↔ %d (fitness %.2f, RMS %.3f m)",
                     match.old, match.new, match.fitness, match.rmse_m)
        self._pending = [m for m in self._pending if m not in accepted]
        self._last_registration = self.graph.keyframes - 1
        self.graph.update()
        self.stats.place_matches += len(accepted)
        return True

    def _window(self, old: int, new: int) -> SearchWindow:
        """How far from the estimate's guess the odometry's drift between the two keyframes
        can put the match: 3σ of the drift plus the match's own σ, capped (see the
        configuration's ``max_window_yaw_rad``). Searched by the registration, and the gate
        on its answer."""
        config = self.config
        shift_var, drift_yaw = self.chain.drift(old, new)
        return SearchWindow(min(3 * (math.sqrt(shift_var) + config.sigma_xy_m),
                                config.max_search_radius_m),
                            min(3 * math.sqrt(drift_yaw) + config.sigma_yaw_rad,
                                config.max_window_yaw_rad))

    def _gated(self, request: RegistrationRequest, delta: Pose2) -> bool:
        """Whether the registration is within what the odometry's drift since can explain
        of the estimate's guess at the request."""
        window = request.window or self._window(request.old, request.new)
        error = between_pose2(request.guess, delta)
        if math.hypot(error[0], error[1]) > window.xy_m or abs(error[2]) > window.yaw_rad:
            log.info("place match %d → %d rejected: %.2f m, %.1f° off the estimate",
                     request.old, request.new, math.hypot(error[0], error[1]),
                     math.degrees(error[2]))
            return False
        return True
