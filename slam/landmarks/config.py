"""Typed configuration of the landmark SLAM backend, every default in one place.

Noise constants carry their units in their names. The odometry noise defaults describe a
T265-like tracking camera (about 1 % drift of the distance, a slowly wandering heading); a
different odometry source gives its own ``OdometryNoise``. The root configuration holds a
:class:`SlamConfig` as its ``slam`` section (the occupancy grid's is ``grid``).
"""

from __future__ import annotations

import math
from enum import StrEnum

from pydantic import Field, NonNegativeFloat, model_validator

from seatcane_common.config_base import FrozenModel

# The world frame is the first keyframe: its prior only pins the gauge.
PRIOR_XY_SIGMA_M = 1e-3
PRIOR_YAW_SIGMA_RAD = 1e-3
# Two landmarks found to be one object are tied by a zero-offset factor, Cauchy-robust, so
# a false tie gives way to the odometry instead of tearing the map (much stiffer makes the
# system ill-conditioned for Cholesky).
MERGE_TIE_SIGMA_M = 0.05
MERGE_TIE_CAUCHY_K = 3.0   # in σ: a tie off by more than ~15 cm starts to give way
# A landmark whose every measurement was proven wrong is held by a prior this loose.
ORPHAN_PRIOR_SIGMA_M = 100.0
# A gyro's heading factor leaves the translation free: x-y σ this large (m).
GYRO_FREE_XY_SIGMA_M = 1e3
# A measurement factor is never trusted more than this, whatever the observation claims.
MIN_MEASUREMENT_SIGMA_M = 0.01


class OdometryNoise(FrozenModel):
    """Noise of one odometry increment between keyframes: σ grows with what was travelled."""

    translation_sigma_per_m: float = Field(0.02, gt=0)     # m of error per m travelled
    translation_floor_sigma_m: float = Field(0.005, gt=0)  # however short the step
    # rad of error per rad turned (8x the T265-like source's 0.25 %). Twice the source's,
    # 0.005, was tried (2026-12-25): a scan's keyframes that saw nothing could no longer turn
    # the map to fit one biased bearing (café 6, seed 3: seat RMSE 0.115 -> 0.094 m; the
    # association sweep's landmark RMSE 0.0946 -> 0.0922 m), but in the session's walks a
    # classroom trial of the choice study then chose a seat of regret 0.90. Not kept.
    yaw_sigma_per_rad: float = Field(0.02, gt=0)
    yaw_sigma_rad_per_s: float = Field(math.radians(0.1), ge=0)  # heading wander with time
    yaw_floor_sigma_rad: float = Field(math.radians(0.2), gt=0)
    # A bias of the heading rate the source may carry (σ, rad/s). Its heading error grows
    # linearly with time, which a chain of independent increments underestimates over a
    # long excursion: the loop-closure gates add it (the factors stay independent).
    yaw_bias_sigma_rad_per_s: float = Field(math.radians(0.02), ge=0)


class KeyframePolicy(FrozenModel):
    """A new keyframe when the camera has moved, turned or waited this much."""

    distance_m: float = Field(0.4, gt=0)
    angle_rad: float = Field(math.radians(15.0), gt=0)
    interval_s: float = Field(2.0, gt=0)


class AssociationConfig(FrozenModel):
    """Data association: gates, the tentative landmarks' life, merging, rejection."""

    # χ² gate on the 2-D innovation: 13.8 is the 0.999 quantile (2 dof). Wide, because the
    # Hungarian assignment then picks the best of the gated pairs jointly.
    gate_chi2: float = Field(13.8, gt=0)
    # In the gates, no observation is taken as more uncertain than this along any axis (m):
    # the projection's covariance of a half-hidden chair at 4–5 m reaches 0.3–0.4 m while
    # its error stays near 0.1 m (mean NEES 0.36 over two cafés' chairs), and a gate that
    # wide took a table's neighbouring chair, 1.1 m off, into the same landmark whenever
    # its own was missed. Not tighter: at 0.15 m four sightings of room 2's chair 0.74 m off
    # the rest (seen half hidden, their σ rightly large) became a second landmark. The
    # factors keep the projection's covariance. None: no cap (a dataset's own covariances).
    gate_max_sd_m: float | None = Field(0.2, gt=0)
    # Landmarks farther than this (plus 3σ of the pose) from the observation are not gated.
    candidate_radius_m: float = Field(2.5, gt=0)
    # A landmark seen within this many keyframes is associated frame by frame (gated through
    # the odometry chain since); an older one only through loop closure's map matching.
    recent_keyframes: int = Field(30, ge=0)
    # Tentative landmarks: seen in this many frames to enter the graph; forgotten when not
    # seen for this long before that (a false detection does not come back).
    confirm_hits: int = Field(3, ge=1)
    # Things that move with people (by the class's role): a person shifts, leans, turns,
    # sits with the legs forward, and what is seen of them is a different part from each
    # side; a bag is picked up, hung on a chair back, half hidden by it. This much (m) is
    # added in quadrature to their factors' σ, so that they would be mapped where they are
    # but not steer the trajectory as the furniture does. Off by default (2026-12-25):
    # traced on a generated café (association sweep, miss rate 0.1, seed 2) people's
    # sightings lay 6-7 cm nearer the camera than the person, a bag's 8-9 cm (a chair's 2
    # cm), and the map they steered was 1.7 % small (the odometry's 0.5 %); with
    # {"human": 0.3, "occupied": 0.15} the sweep's landmark RMSE went 0.0970 -> 0.0864 m and
    # its losing figures 9 -> 4, but in the choice study two café and classroom trials that
    # agree without it chose other seats (regret 0.15 each; the study's 100 at 92 % with it,
    # not run without). Its first run also loosened the residual check by the same σ; the
    # check now keeps the observation's own covariance (a sighting 1 m off is no less wrong).
    # Keyed by role (``semantics.roles.ClassRole``; the root config checks the keys).
    movable_sigma_m: dict[str, NonNegativeFloat] = Field(default_factory=dict)
    tentative_timeout_s: float = Field(3.0, gt=0)
    # ... unseen for that long *while in view* (``PlanarFrame.view``, where the source knows
    # its camera): an object glimpsed at the edge of a turn and out of view until the turn
    # comes back to it was not missed by the detector, and its first sightings wait for
    # the next (at half the detections missed, a café's chair walked round was glimpsed
    # twice 9 s in, then at 35 s and 46 s: five sightings in three tentatives, all expired,
    # and never a landmark). Not past this age, however long out of view (the odometry's
    # drift grows). None: the plain timeout, in view or not — the default for now: at 30 s
    # the association study's recall went 0.991 → 0.996 (the EKF's better figures 15 → 10),
    # but the session's seat changed in two of the choice study's first four cafés (near
    # ties, regret 0.02 and 0.05; both agree with it off), not yet understood.
    tentative_max_age_s: float | None = Field(None, gt=0)
    # In view: this far inside the view's sides (an object cut by the frame's edge may go
    # undetected) and at least this far off (nearer, a low object is under the camera's
    # view: pitched 25° down, it sees the floor from about 0.6 m).
    tentative_view_margin_deg: float = Field(5.0, ge=0.0, lt=90.0)
    tentative_view_min_range_m: float = Field(0.6, ge=0.0)
    # A tentative kept so past ``tentative_timeout_s`` joins only a sighting inside this
    # tighter gate (χ² 0.95, 2 dof): a glimpse of a far table half hidden, kept 12 s out of
    # view, took the next table seen there, 1 m off, inside the 0.999 gate, and the landmark
    # of both misled the loop closure (a café's landmark RMSE 0.14 → 0.41 m).
    tentative_stale_gate_chi2: float = Field(5.99, gt=0)
    # When the map is settled (``ObjectSlam.finish``), an expired tentative joins a
    # landmark that is the only one of a compatible class inside the χ² gate
    # (``gate_chi2``, the gates' capped covariances) and was never seen in one frame with
    # it: most were glimpses of an object on a revisit before the loop closed, when its
    # landmark was old and no candidate for the frame's gates. Its measurements go into
    # the graph and face the residual check like any other. Off, they are lost: 2–3 % of
    # a café's sightings, recall the EKF baseline (which keeps every sighting) does not
    # lose. A glimpse placed across a loop closes it: not done with loop closure off.
    absorb_expired: bool = True
    # ... or, several landmarks inside that wide gate, the nearest when every other is
    # farther by this much χ² (6: 20 times less likely, the covariances alike). The gate
    # holds the odometry's drift since the landmark was seen, so on a revisit a table's
    # neighbouring chairs 1 m off pass it too: in two cafés every glimpse of a mapped chair
    # left lost lay at χ² 0.0–0.4 from its own landmark and 6.2–13.5 from the next. None:
    # only the one landmark inside the gate.
    absorb_margin_chi2: float | None = Field(6.0, gt=0)
    # ... and the expired tentatives left over that are one object between them (a chair
    # glimpsed now and then through a gap, never three times inside the timeout: the
    # study's "missed" landmarks) become a landmark: tracks of compatible classes, never
    # seen in one frame, each inside the other's gate (``tentative_stale_gate_chi2``, the
    # tighter one: they are fused across time, the odometry chain's drift between them in
    # the gate), grouped nearest first; a group seen in ``confirm_hits`` frames in all
    # joins the one landmark it gates, or becomes one where it gates none. Same condition
    # as ``absorb_expired`` (loop closure on). A contrario: a group is kept only when
    # fewer than ``confirm_expired_max_chance`` groups as large would form by chance
    # among the expired tracks of its class, were they strewn uniformly over the mapped
    # area (``tentatives.chance_groups``). At 2 false detections a frame the pass, without
    # it, made four landmarks of nothing, fed three chairs false sightings and found no
    # chair: its seven groups' figures were 4.3–13.6; the real objects' in three cafés
    # 0.013–0.23 (a chair glimpsed five times, two people). 1: the usual a contrario bound.
    confirm_expired: bool = True
    confirm_expired_max_chance: float = Field(1.0, gt=0)
    # Landmark covariances are refreshed from iSAM2 at most every this many keyframes (a
    # marginal of an old landmark costs milliseconds in a large graph; between refreshes the
    # cached one is used — it only shrinks as the landmark is seen again).
    marginal_refresh_keyframes: int = Field(20, ge=1)
    # A pair refused as one of several it could be (``merge``'s rivals) waits twice as long
    # each time it is refused so, up to this, while no tie is made (after one, from twice
    # the refresh again): only a tie (a loop closure, a merge) tightens the drift between
    # sightings far apart in time that made it ambiguous, and its joint marginal costs
    # 7-10 ms at 1,000 keyframes. A tie does not make it due at once (``RefusedMerge``).
    rivalled_merge_max_wait_keyframes: int = Field(320, ge=1)
    # Two landmarks closer than this (χ², 2 dof, 0.95) and never seen in one frame together
    # are one object: merged.
    merge_chi2: float = Field(5.99, gt=0)
    merge_radius_m: float = Field(0.6, gt=0)
    # Closer than this, two objects of one kind would stand in one another (chairs side by
    # side stand 0.45 m apart or more, centre to centre): one object, merged even when seen
    # in one frame together (a split mask) or when the χ² refuses (two estimates of one
    # chair, each too sure of itself, 18 cm apart in the hall test).
    overlap_merge_m: float = Field(0.3, ge=0)
    # … and for larger kinds: two tables, pushed together, stand 0.6 m apart centre to
    # centre at the least (a café's small square ones); a classroom's 1.2 m desks, seen
    # end-on and side-on from the back row, were mapped two and three times each 0.2–0.5 m
    # apart, and every chair behind them had its table term counted as often.
    overlap_merge_by_class_m: dict[str, float] = Field(
        default_factory=lambda: {"dining table": 0.5})
    # Two landmarks seen more than ``recent_keyframes`` apart: the odometry's drift between
    # their sightings enters their χ², they merge by the overlap rule only while that drift
    # is under this (1σ), and by the χ² only when no third landmark passes it too (else it
    # is a loop closure's to match, with the map around it: one landmark drifted onto
    # another proves nothing — a lap of 400 m laid a chair 14 m off onto the first one).
    merge_drift_sigma_m: float = Field(0.15, ge=0)
    # A measurement whose residual after optimisation exceeds this χ² (0.9999, 2 dof) was a
    # wrong association: its factor is removed.
    reject_chi2: float = Field(18.4, gt=0)
    # Seats are confused among themselves by detectors (chair ↔ couch): any seat class may
    # associate with any seat landmark. Other roles need the same class.
    seat_classes_interchangeable: bool = True


    def extra_sigma_m(self, role: str) -> float:
        """What a factor of this role gets added to its σ (``movable_sigma_m``)."""
        return self.movable_sigma_m.get(role, 0.0)

class LoopClosureConfig(FrozenModel):
    """Loop closure: matching the landmarks seen lately to those not seen for long, and
    merging landmarks that turn out to be one object. Disabled, neither happens, nor does
    place recognition (for measuring what loop closure brings)."""

    enabled: bool = True
    every_keyframes: int = Field(5, ge=1)
    # Old landmarks within this (plus 3σ of the pose) of the current pose are matched.
    search_radius_m: float = Field(6.0, gt=0)
    # A match needs this many landmark pairs brought together by one rigid transform.
    min_matches: int = Field(5, ge=2)
    # ... and this many more than any rival transform more than a metre away, and more
    # than this share of them at most: along a row of like objects a transform shifted by
    # some of them matches nearly as well (a 400 m lap of chairs 2 m apart matched 9 of its
    # last 10 onto the first ones, shifted by 15 chairs, against a rival's 7).
    min_margin: int = Field(2, ge=1)
    max_rival_share: float = Field(0.5, ge=0, le=1)
    # How well two maps of one place agree, per landmark (σ), the χ² a pair must pass
    # (0.95, 2 dof: tight, a false loop is worse than a missed one), and a rotation between
    # the maps allowed beyond the heading drift of the odometry chain.
    match_sigma_m: float = Field(0.1, gt=0)
    match_chi2: float = Field(5.99, gt=0)
    # A landmark that bridges the two maps (seen when the matched old ones were last seen,
    # and again after) holds both maps' frame, the graph having both its sightings: the
    # match may move it no further than this χ² (0.999, 2 dof) of what the fitted transform
    # is unsure of there, its σ and the drift since it was last seen allow.
    anchor_chi2: float = Field(13.82, gt=0)
    max_rotation_rad: float = Field(math.radians(2.0), gt=0)
    # A relocalised pose must be one the drift allows: χ² 0.99 quantile, 3 dof. Not 0.999:
    # the odometry noise the backend assumes is ~3× the T265-like source's (2 % a metre
    # against its 0.7 % scale error), so a true loop sits well inside 1σ, and a café of
    # tables alike offers a false one further out — a table first seen matched onto one
    # seen 60 keyframes before, 2.78 m off, at 3.8σ of the drift (0.73 m) with 7 landmarks
    # agreeing, and the later, true closure was 0.18 m (association trial drift=1/r2).
    pose_gate_chi2: float = Field(11.34, gt=0)


class RegistrationWorkerMode(StrEnum):
    """Where keyframe registrations run (``registration_worker``)."""

    PROCESS = "process"   # a child process: the frame loop never waits on Open3D
    INLINE = "inline"     # the caller's thread, at the request (profiling; same answers)


class CoarseRegistration(StrEnum):
    """How two keyframe clouds are first brought together, before ICP refines the match."""

    # A search over every planar motion the drift allows, scoring how well the new cloud's
    # footprint lands on the old one's (correlative scan matching, as for 2-D lidar).
    CORRELATIVE = "correlative"
    # FPFH features matched mutually, a planar RANSAC over the matches: needs no window,
    # but a corridor's walls give few distinctive features.
    FPFH = "fpfh"


class PlaceRecognitionConfig(FrozenModel):
    """Keyframe place recognition by registering point clouds (``place_recognition``).

    The nearest few old keyframes (this much older) this close by the estimate are tried,
    the clouds filtered to this voxel; a match must overlap this much with this small an RMS
    (depth noise at 2–4 m alone gives about 4 cm at 2 voxels' correspondence distance).
    Matches are verified against each other (``loop_verification``): one that moves the
    estimate by more than the consistency tolerance needs ``min_consistent_matches``
    mutually consistent ones among those of the last ``consistency_window_keyframes``. It
    enters as a between-factor of these σ inside a Cauchy kernel, so a false loop cannot
    wreck the map. Off with ``enabled``, and with loop closure.
    """

    enabled: bool = True
    min_age_keyframes: int = Field(40, ge=1)
    cloud_search_radius_m: float = Field(3.0, gt=0)
    # When no old view is that near: as far as the drift's 3σ (the view's turn widened by
    # its heading's 3σ), up to this, every far_search_spacing_keyframes — the registration
    # searches the drift's window, and the match is still gated on it (``drift``). Not
    # more often: every 3 keyframes, the 4-rooms floor's corridor (rooms alike at a fixed
    # pitch) matched itself shifted, consistently over two keyframes, in both layouts.
    max_search_radius_m: float = Field(10.0, gt=0)
    far_search_spacing_keyframes: int = Field(10, ge=1)
    # Old views facing the new one within this turn can overlap it enough to register.
    max_view_turn_deg: float = Field(45.0, gt=0, le=180)
    # At the walk's end, its last this many views are each searched as far as the drift
    # allows (``PlaceRecognizer.drain``): a revisit in the last keyframes has had one far
    # search at most, and no second match to confirm it. 0: none.
    final_search_keyframes: int = Field(5, ge=0)
    # Ranking old views: a turn of one radian separates two views about as much as a walk
    # of this many metres (what an 87° field of view shares at 2–4 m).
    view_turn_m: float = Field(3.0, ge=0)
    place_candidates: int = Field(2, ge=1)
    registration_spacing_keyframes: int = Field(5, ge=1)  # after a match, wait this long
    # The keyframe cloud: depth pixels kept one in stride² before levelling and filtering.
    cloud_stride: int = Field(4, ge=1, le=16)
    voxel_m: float = Field(0.05, gt=0)
    # Points this close to the floor, or above a person's head, say little about the place.
    floor_cut_m: float = Field(0.15, ge=0)
    ceiling_cut_m: float = Field(2.0, gt=0)
    # A view with fewer points than this (a wall at arm's length) is not registered.
    min_points: int = Field(50, ge=3)
    # Prepared keyframe clouds kept with their features (a few MB each at 5 cm voxels).
    cache_keyframes: int = Field(16, ge=1)
    # Planar RANSAC: hypotheses drawn (Open3D's run drew up to 20 000 for six degrees of
    # freedom; two matches per hypothesis need far fewer for the same confidence), the
    # matches a hypothesis is built from no closer together than this many voxels (a short
    # pair fixes the yaw poorly), and how far their two lengths may differ (Open3D's
    # edge-length checker at 0.9).
    # The coarse step. Correlative: on the floor of 4 rooms a side, 53 of 84 pairs of views
    # truly within 2 m and 45° of each other at the loop's end registered to their true
    # motion (FPFH: 16), the estimate 2–4 m off; about 60 ms a pair against FPFH's 300 ms
    # of features per cloud.
    coarse: CoarseRegistration = CoarseRegistration.CORRELATIVE
    # Correlative search: the footprints rasterised at this cell, the old one blurred into a
    # likelihood field of this σ, the yaw tried at this step (ICP refines within 2 voxels:
    # 1° moves a point 9 cm at 5 m), over the drift's window, never narrower than these
    # (the estimate's own error where no drift is claimed).
    correlation_cell_m: float = Field(0.05, gt=0)
    correlation_field_sigma_m: float = Field(0.05, gt=0)
    correlation_yaw_step_rad: float = Field(math.radians(1.0), gt=0)
    min_window_xy_m: float = Field(0.5, gt=0)
    min_window_yaw_rad: float = Field(math.radians(10.0), gt=0)
    # … and never wider than this turn, nor than max_search_radius_m: after a long walk the
    # drift's 3σ reaches 25 m and 70°, and a corridor matches itself somewhere in a window
    # that wide (a window that must be capped misses a loop rather than make a false one).
    max_window_yaw_rad: float = Field(math.radians(30.0), gt=0)
    # A match is ambiguous, and refused, when a motion more than correlation_distinct_m
    # from it scores more than this share of its score. On the floors' loop ends (3 and 4
    # rooms a side; the start's views against the last 40 keyframes'), of the matches ICP
    # verified, the true ones had rivals at 0.5–0.95 of their score, the false ones (a
    # corridor of rooms alike, matched one room along) at 0.6–1.0, mostly above 0.9: at
    # 0.8, 62 of 97 true ones pass and 19 of 292 false ones (the 3-rooms floor's false
    # loop, at 0.97–0.99, is refused); PCM and the drift's gate see to the rest.
    correlation_distinct_m: float = Field(0.5, gt=0)
    correlation_max_rival_ratio: float = Field(0.8, gt=0, le=1)
    ransac_hypotheses: int = Field(4000, ge=1)
    min_pair_span_voxels: float = Field(4.0, ge=0)
    edge_length_similarity: float = Field(0.9, gt=0, le=1)
    min_fitness: float = Field(0.5, ge=0, le=1)
    max_rmse_m: float = Field(0.05, gt=0)
    # The clouds are level, so a real match has no roll or pitch to speak of (rotation
    # matrix entries; 0.1 ≈ 6°: at 0.05, 16 of the 53 true matches above were refused,
    # ICP's small tilts where the cut clouds hold mostly walls). Its height offset is not
    # checked unless given (m): walls leave it unobservable — ICP put true matches on that
    # floor 0.1–0.3 m apart in height (at a 0.1 m check only 29 of the 53 passed).
    max_tilt: float = Field(0.1, gt=0)
    max_height_offset_m: float | None = Field(None, gt=0)
    consistency_xy_m: float = Field(0.25, gt=0)
    consistency_yaw_rad: float = Field(math.radians(3.0), gt=0)
    consistency_window_keyframes: int = Field(15, ge=1)
    min_consistent_matches: int = Field(2, ge=1)
    sigma_xy_m: float = Field(0.05, gt=0)
    sigma_yaw_rad: float = Field(math.radians(1.0), gt=0)
    cauchy_k: float = Field(10.0, gt=0)   # in σ: the match is verified against the drift first
    # Registrations run off the frame loop; a request's answer is taken at the first
    # keyframe this long after it in the walk's own time (the frames' stamps: live, the
    # clock's; in a simulation or a replay, the recording's — so a run gives the same map
    # on any machine, the loop waiting only when the worker is later still). 2 s: at a
    # revisit each keyframe asks for two registrations, and the answers came back 1.1 s
    # (median; 1.3 s at most) after the request on the 2-rooms floor, the worker's queue
    # included, while the keyframes came 0.5–2 s apart. No keyframe asks while this many
    # are open: 8 binds only a configuration that asks for more (at 4 the 4-rooms floor's
    # second layout lost its loop: the far search that found it was refused while near
    # requests were open).
    worker: RegistrationWorkerMode = RegistrationWorkerMode.PROCESS
    result_latency_s: float = Field(2.0, ge=0)
    max_open_registrations: int = Field(8, ge=1)
    worker_nice: int = Field(5, ge=0, le=19)   # the child's priority below the loop's

    @model_validator(mode="after")
    def _far_reaches_past_near(self) -> PlaceRecognitionConfig:
        if self.max_search_radius_m < self.cloud_search_radius_m:
            raise ValueError(f"max_search_radius_m ({self.max_search_radius_m} m) is under "
                             f"cloud_search_radius_m ({self.cloud_search_radius_m} m): the "
                             "search as far as the drift allows would reach less far")
        return self


class DepartureConfig(FrozenModel):
    """When a mapped person counts as gone (``slam.departures``)."""

    enabled: bool = True
    # Detector runs in a row with the place in view and no observation joined: 10 is a
    # third of a second at 30 Hz (a second with the live worker): a detector's misses of
    # someone in plain view come one or two at a time, not ten in a row.
    frames: int = Field(10, ge=1)
    # Heights above the floor sampled on the person's axis: a seated person's trunk and a
    # standing one's (above a chair's seat).
    heights_m: tuple[float, ...] = (0.7, 1.0, 1.3)
    # Depth this much nearer than the place is something in front of it: hidden, no news.
    margin_m: float = Field(0.5, gt=0)
    # Where a view can judge: nearer than 1.2 m a standing person does not fit the frame
    # (a down-pitched cane camera cuts their head or legs; the cut box gives no observation:
    # a person 0.8 m from a user looking round was forgotten so); beyond 5 m the depth is
    # too poor.
    range_m: tuple[float, float] = (1.2, 5.0)
    window_px: int = Field(5, ge=1)              # the depth's median over a square this wide


class SlamConfig(FrozenModel):
    """The landmark backend: odometry noise, keyframes, association, loop closure."""

    odometry: OdometryNoise = Field(default_factory=OdometryNoise)
    keyframes: KeyframePolicy = Field(default_factory=KeyframePolicy)
    association: AssociationConfig = Field(default_factory=AssociationConfig)
    loop_closure: LoopClosureConfig = Field(default_factory=LoopClosureConfig)
    place_recognition: PlaceRecognitionConfig = Field(default_factory=PlaceRecognitionConfig)
    departures: DepartureConfig = Field(default_factory=DepartureConfig)
    # Huber kernel on landmark factors (in σ): a wrong association pulls only linearly.
    huber_k: float = Field(1.345, gt=0)
    relinearize_threshold: float = Field(0.01, gt=0)
    # Relinearise every 10th update (GTSAM's default): after a loop closure, relinearising
    # every step re-eliminates most of the graph each frame.
    relinearize_skip: int = Field(10, ge=1)
