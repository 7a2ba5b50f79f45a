"""The simulated walking user: follows the codes, reacts late, collides, stops at the goal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane_common.transforms import wrap_angle
from sim.config import UserConfig
from sim.user import SimulatedUser
from sim.venues import Venue, parse_venue

HARD, SOFT = 1.0, 0.5


def _room(objects: str = "[]") -> Venue:
    return parse_venue("walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\n"
                       f"objects: {objects}\nstart: {{pose: [1, 1, 0]}}\n")


def _steer(user: SimulatedUser, goal: tuple[float, float], t: float) -> None:
    """The paper's five codes from the bearing error (hard beyond 30°, soft beyond 10°)."""
    x, y, yaw = user.pose
    error = math.degrees(wrap_angle(math.atan2(goal[1] - y, goal[0] - x) - yaw))
    if error > 30:
        user.feel(t, HARD, 0.0)
    elif error > 10:
        user.feel(t, SOFT, 0.0)
    elif error < -30:
        user.feel(t, 0.0, HARD)
    elif error < -10:
        user.feel(t, 0.0, SOFT)
    else:
        user.feel(t, 0.0, 0.0)


def _guide(user: SimulatedUser, goal: tuple[float, float], seconds: float) -> None:
    t = 0.0
    while t < seconds and not user.reached:
        _steer(user, goal, t)
        user.advance(0.1)  # guidance at 10 Hz, as the session will run it
        t += 0.1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reaches_a_chair_in_an_empty_room_without_contact(seed: int) -> None:
    # Start 2 m from every wall, so the 1.4 m cane cannot touch one while turning.
    venue = _room("[{id: c1, class: chair, pose: [4.5, 4.5, -2.36]}]")
    rng = np.random.default_rng(seed)
    user = SimulatedUser(venue, (2.2, 2.2, float(rng.uniform(-math.pi, math.pi))), rng=rng,
                         goal_id="c1")
    user.start_guidance()
    _guide(user, (4.5, 4.5), 60.0)
    assert user.reached and user.collisions == 0
    assert user.reached_t is not None and user.reached_t < 30.0


def test_walking_into_a_wall_makes_contacts_and_is_blocked() -> None:
    user = SimulatedUser(_room(), (3.0, 3.0, 0.0), UserConfig(heading_noise_deg_per_sqrt_s=0.0),
                         goal_id=None)
    user.start_guidance()
    user.feel(0.0, 0.0, 0.0)  # straight ahead, towards the wall at x = 6
    user.advance(15.0)
    assert user.collisions >= 1
    assert {c.object_id for c in user.contacts} == {"wall"}
    assert user.pose[0] < 6.0 - UserConfig().body_radius_m + 1e-9  # never through the wall
    first = user.contacts[0]
    assert first.part == "cane"  # the cane reaches the wall before the body does
    assert first.activity == "walking" and first.walked_m > 0.0


def test_walking_into_a_box_counts_it() -> None:
    venue = _room("[{id: b1, class: box, pose: [3.5, 1.0, 0]}]")
    user = SimulatedUser(venue, (1.0, 1.0, 0.0), UserConfig(heading_noise_deg_per_sqrt_s=0.0))
    user.start_guidance()
    user.feel(0.0, 0.0, 0.0)
    user.advance(10.0)
    assert [c.object_id for c in user.contacts] == ["b1"]  # debounced: one contact, held
    assert user.pose[0] < 3.25


def test_reaction_delay_and_soft_turns_at_half_rate() -> None:
    config = UserConfig(reaction_delay_s=0.5, turn_rate_deg_s=60.0)
    user = SimulatedUser(_room(), (3.0, 3.0, 0.0), config)
    user.start_guidance()
    user.feel(0.0, HARD, 0.0)
    user.advance(0.48)
    assert user.pose[2] == pytest.approx(0.0, abs=1e-12)  # not yet felt
    user.advance(1.02)  # turning from 0.5 s to 1.5 s at 60°/s
    assert math.degrees(user.pose[2]) == pytest.approx(60.0, abs=1.5)
    soft = SimulatedUser(_room(), (3.0, 3.0, 0.0), config)
    soft.start_guidance()
    soft.feel(0.0, 0.0, SOFT)
    soft.advance(1.5)
    assert math.degrees(soft.pose[2]) == pytest.approx(-30.0, abs=1.5)


def test_start_sequence_and_unguided_user_stand_still() -> None:
    user = SimulatedUser(_room(), (3.0, 3.0, 0.0))
    user.feel(0.0, 0.0, 0.0)
    user.advance(2.0)
    assert user.pose == (3.0, 3.0, 0.0)  # not guided yet
    user.start_guidance()
    # The paper's start sequence: both motors 750 ms on, 750 ms off, for 3 s.
    for k in range(4):
        on = 1.0 if k % 2 == 0 else 0.0
        user.feel(2.0 + 0.75 * k, on, on)
    user.advance(3.0)
    assert user.pose[:2] == pytest.approx((3.0, 3.0), abs=1e-9)
    user.advance(3.0)  # after the sequence, no vibration: walk
    assert user.pose[0] > 3.5


def test_walking_speed_and_camera_follows_the_cane() -> None:
    config = UserConfig(walking_speed_m_s=0.8, heading_noise_deg_per_sqrt_s=0.0,
                        reaction_delay_s=0.0)
    user = SimulatedUser(_room(), (0.5, 3.0, 0.0), config)
    user.start_guidance()
    user.feel(0.0, 0.0, 0.0)
    yaws = []
    for _ in range(40):
        user.advance(0.1)
        forward = user.camera_pose()[:3, 2]  # optical z axis in the venue frame
        yaws.append(math.degrees(math.atan2(forward[1], forward[0])))
    assert user.state.distance_m == pytest.approx(3.2, abs=0.05)
    assert max(yaws) > 10 and min(yaws) < -10  # the camera sweeps with the cane


def test_nan_motor_command_is_refused() -> None:
    from sim.errors import SimError

    user = SimulatedUser(_room(), (3.0, 3.0, 0.0))
    with pytest.raises(SimError, match="finite"):
        user.feel(0.0, float("nan"), 0.0)


def test_user_follows_each_of_the_papers_five_codes() -> None:
    # The haptics stage turns a code into motor intensities; the user feels only those.
    from haptics.codes import TurnCode, intensities

    config = UserConfig(reaction_delay_s=0.0, heading_noise_deg_per_sqrt_s=0.0)
    expected_turn = {TurnCode.HARD_LEFT: 60.0, TurnCode.SOFT_LEFT: 30.0, TurnCode.STRAIGHT: 0.0,
                     TurnCode.SOFT_RIGHT: -30.0, TurnCode.HARD_RIGHT: -60.0}
    for code, degrees_per_s in expected_turn.items():
        user = SimulatedUser(_room(), (3.0, 3.0, 0.0), config)
        user.start_guidance()
        user.feel(0.0, *intensities(code))
        user.advance(1.0)
        assert math.degrees(user.pose[2]) == pytest.approx(degrees_per_s, abs=1.5), code
        walked = math.dist(user.pose[:2], (3.0, 3.0))
        assert (walked > 0.5) == (code is TurnCode.STRAIGHT), code  # turns are in place


def test_a_cane_resting_on_a_wall_when_the_walk_begins_is_no_touch_until_it_touches_again(
        ) -> None:
    """Where the scan left the user facing a wall a metre off, the cane held ahead already
    rests on it: felt before the walk, not a touch of the walk. Turned away and back (the
    contact let go for longer than the debounce), it is one."""
    config = UserConfig(heading_noise_deg_per_sqrt_s=0.0, reaction_delay_s=0.0,
                        turn_rate_deg_s=90.0)
    user = SimulatedUser(_room(), (5.0, 3.0, 0.0), config)   # the wall at x = 6, 1 m ahead
    user.start_guidance()
    user.feel(0.0, 0.0, 0.0)
    user.advance(0.01)
    user.feel(user.state.t, 0.0, 0.0)   # standing still (the code is felt, not yet walked)
    assert user.contacts == []
    user.feel(user.state.t, HARD, 0.0)  # turn left, away from the wall: 2 s for 180°
    user.advance(2.0)
    user.feel(user.state.t, 0.0, HARD)  # and back
    user.advance(2.0)
    assert [c.object_id for c in user.contacts] == ["wall"]


def test_each_obstacle_is_counted_once_in_the_phase_it_was_first_touched() -> None:
    from sim.user import Activity, Contact, obstacles_by_phase

    contacts = [
        Contact(1.0, "bin", "cane", (0.0, 0.0), Activity.TURNING, 0.0),      # the first turn
        Contact(3.0, "bin", "cane", (0.0, 0.0), Activity.WALKING, 1.2),      # again: not counted
        Contact(4.0, "chair", "cane", (0.0, 0.0), Activity.WALKING, 1.5),
        Contact(6.0, "wall", "body", (0.0, 0.0), Activity.TURNING, 2.0),     # a later turn
        Contact(7.0, "box", "cane", (0.0, 0.0), Activity.STANDING, 2.4),
        Contact(0.5, "bag", "cane", (0.0, 0.0), Activity.STANDING, 0.0),    # no turn yet
    ]
    assert obstacles_by_phase(list(reversed(contacts))) == {
        "first_turn": 1, "turning": 1, "walking": 1, "standing": 2}
