"""``seatcane social score``: a venue's seats scored from its ground-truth map."""

from __future__ import annotations

from semantics.config import RoleConfig
from semantics.roles import role_of
from sim.groundtruth import rasterize_venue
from sim.venues import Venue
from sim.venues.loader import venue_from_dict
from social.config import SocialConfig
from social.scoring import MapObject, Selection, ranking_rows, score_seats

# The ground truth is rasterised finer than the mapped grid (5 cm is the grid's default too).
TRUTH_RESOLUTION_M = 0.05


def venue_objects(venue: Venue, roles: RoleConfig | None = None) -> list[MapObject]:
    """The venue's objects as a perfect object map would hold them, each with its role in
    the configured taxonomy (objects of an ignored class left out)."""
    objects = []
    for obj in venue.objects:
        role = role_of(obj.cls, roles)
        if role is not None:
            objects.append(MapObject(obj.id, obj.cls, obj.position,
                                     obj.yaw if obj.is_seat else None, role=role))
    return objects


def score_venue(venue: Venue, user: tuple[float, float, float] | None = None,
                config: SocialConfig | None = None, roles: RoleConfig | None = None
                ) -> Selection:
    """Rank the seats on the venue rasterised at 5 cm, the user at ``user`` (venue frame;
    default: the venue's start pose)."""
    return score_seats(rasterize_venue(venue, TRUTH_RESOLUTION_M), venue_objects(venue, roles),
                       user or venue.start.pose, config)


def selection_json(selection: Selection) -> dict[str, object]:
    return {"chosen": selection.chosen, "reason": selection.reason,
            "ranking": ranking_rows(selection, rays=True)}


def with_expected_seat(data: dict[str, object], config: SocialConfig | None = None,
                       roles: RoleConfig | None = None) -> dict[str, object]:
    """Generated venue data with ``expected.preferred``: the seat the ground-truth scorer
    chooses from the start pose (none when it chooses none)."""
    chosen = score_venue(venue_from_dict(dict(data)), config=config, roles=roles).chosen
    if chosen is None:
        return dict(data)
    return {**data, "expected": {"preferred": [chosen]}}

