"""The live viewer (meshcat, on 127.0.0.1 only): what the system believes, as in the
paper's Fig. 3.

Layers: the occupancy grid (free dark purple, occupied light grey, unknown mid grey) as a
texture on the floor; the mapped objects (seats orange, people blue, the rest grey; each
named by class and landmark in meshcat's scene tree) with their 95 % covariance ellipses;
the chosen seat's anchor rays (green where they meet something, red where not); the
planner's tree (white), the unpruned path (orange), the pruned path (cyan); the user's
heading (magenta) and the trajectory (yellow); any walk further to look (pink); and beside
the map a panel with the choice explained as ``run.json`` has it: the sentence, then the
ranking (landmark, class, score, verdict).
"""

from __future__ import annotations

import logging
import math
import subprocess
import sys
import textwrap
import time
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from seatcane_common.errors import SeatcaneError
from seatcane_common.grid import CellState

if TYPE_CHECKING:
    from seatcane.session import Session

log = logging.getLogger(__name__)

SERVER_START_TIMEOUT_S = 20.0
# χ² 2 dof, 0.95: the ellipse that holds the landmark with 95 % probability.
ELLIPSE_CHI2 = 5.99
FLOOR_COLOURS = {CellState.FREE: (60, 20, 70), CellState.OCCUPIED: (230, 230, 230),
                 CellState.UNKNOWN: (120, 120, 120)}   # RGB
ROLE_COLOURS = {"seat": 0xFF9900, "human": 0x3399FF}
EXPLORE_COLOUR = 0xFF69CB
# The choice panel: its size on the floor beside the map, its pixels, the rows it lists.
PANEL_M = (4.0, 3.0)
PANEL_PX = (800, 600)
PANEL_RANKING_ROWS = 12


class ViewerError(SeatcaneError):
    """The viewer could not start."""


class Viewer:
    """A meshcat server on loopback, and the drawing of a session into it."""

    def __init__(self) -> None:
        import meshcat

        self.process = subprocess.Popen(
            [sys.executable, "-m", "seatcane.viewer_server"], stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL, text=True)
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        urls: dict[str, str] = {}
        assert self.process.stdout is not None
        while len(urls) < 2 and time.monotonic() < deadline:
            line = self.process.stdout.readline().strip()
            if not line and self.process.poll() is not None:
                break
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        if len(urls) < 2:
            self.close()
            raise ViewerError("the meshcat server did not start")
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        self.vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        log.info("viewer at %s", self.web_url)

    @property
    def pid(self) -> int:
        return int(self.process.pid)

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()

    # --- drawing ---------------------------------------------------------------------------
    def draw(self, session: Session) -> None:
        import meshcat.geometry as g
        import meshcat.transformations as tf

        vis = self.vis
        grid = session.grid()
        height, width = grid.shape
        image = np.zeros((height, width, 3), dtype=np.uint8)
        for state, colour in FLOOR_COLOURS.items():
            image[grid.states == state] = colour
        ok, png = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        if not ok:
            raise ViewerError("cannot encode the grid")
        size_x, size_y = width * grid.resolution, height * grid.resolution
        # Grid row 0 (y = origin) is the PNG's row 0: no flip (STACK_NOTES).
        floor = g.Box([size_x, size_y, 0.01])
        texture = g.MeshLambertMaterial(map=g.ImageTexture(
            image=g.PngImage(png.tobytes()), magFilter=1003))
        vis["grid"].set_object(floor, texture)
        vis["grid"].set_transform(tf.translation_matrix(
            [grid.origin[0] + size_x / 2, grid.origin[1] + size_y / 2, -0.01]))
        vis["objects"].delete()
        vis["ellipses"].delete()
        for landmark in session.slam.live_landmarks():
            name = f"objects/{landmark.cls.replace(' ', '_')}_L{landmark.id}"
            role_colour = ROLE_COLOURS.get(landmark.role, 0x999999)
            vis[name].set_object(g.Cylinder(0.8, 0.25),
                                 g.MeshLambertMaterial(color=role_colour, opacity=0.9))
            vis[name].set_transform(
                tf.translation_matrix([landmark.mean[0], landmark.mean[1], 0.4])
                @ tf.rotation_matrix(math.pi / 2, [1, 0, 0]))
            self._line(f"ellipses/L{landmark.id}",
                       _ellipse(landmark.mean, landmark.covariance), 0xFFFFFF, loop=True)
        log_ = session.log
        self._segments("tree", [(a, b) for a, b in log_.tree], 0xFFFFFF)
        self._line("unpruned", log_.unpruned, 0xFF8C00)
        self._line("pruned", log_.waypoints, 0x00FFFF)
        self._rays(session)
        vis["explore"].delete()
        for k, trip in enumerate(log_.explorations):
            self._line(f"explore/{k}", trip.waypoints, EXPLORE_COLOUR)
        self._choice_panel(session, grid.origin[0] + size_x, grid.origin[1] + size_y / 2)
        user = session.user_pose()
        tip = (user[0] + 0.6 * math.cos(user[2]), user[1] + 0.6 * math.sin(user[2]))
        self._line("heading", [np.array(user[:2]), np.array(tip)], 0xFF00FF)
        self._line("trajectory", [np.array(p[:2]) for _, p in log_.poses[::3]], 0xFFFF00)

    def _choice_panel(self, session: Session, x: float, y: float) -> None:
        """The choice explained, as ``run.json`` has it, on a panel east of the map."""
        import meshcat.geometry as g
        import meshcat.transformations as tf

        from seatcane.run import choice_report

        ok, png = cv2.imencode(".png", choice_panel_image(choice_report(session)))
        if not ok:
            raise ViewerError("cannot encode the choice panel")
        material = g.MeshLambertMaterial(map=g.ImageTexture(image=g.PngImage(png.tobytes())))
        self.vis["choice"].set_object(g.Box([PANEL_M[0], PANEL_M[1], 0.01]), material)
        self.vis["choice"].set_transform(tf.translation_matrix(
            [x + 0.5 + PANEL_M[0] / 2, y, -0.01]))

    def _rays(self, session: Session) -> None:
        from social.scoring import ignore_radius, ray_hits

        self.vis["rays"].delete()
        if session.goal is None:
            return
        config = session.config.social.anchor
        seat = np.array(session.goal.position)
        hits = ray_hits(session.grid(), seat, np.zeros(1), config,
                        np.array([ignore_radius(config, mapped=True)]))[0]
        for k, hit in enumerate(hits):
            angle = 2 * math.pi * k / config.n_rays
            end = seat + config.ray_cast_radius_m * np.array([math.cos(angle), math.sin(angle)])
            self._line(f"rays/{k}", [seat, end], 0x00CC00 if hit else 0xCC0000)

    def _line(self, name: str, points: list[NDArray[np.float64]] | NDArray[np.float64],
              colour: int, loop: bool = False) -> None:
        import meshcat.geometry as g

        pts = [np.asarray(p, dtype=np.float64)[:2] for p in points]
        if len(pts) < 2:
            self.vis[name].delete()
            return
        if loop:
            pts.append(pts[0])
        xyz = np.array([[p[0], p[1], 0.05] for p in pts], dtype=np.float32).T
        self.vis[name].set_object(g.Line(g.PointsGeometry(xyz),
                                         g.LineBasicMaterial(color=colour, linewidth=2)))

    def _segments(self, name: str, pairs: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
                  colour: int) -> None:
        import meshcat.geometry as g

        if not pairs:
            self.vis[name].delete()
            return
        xyz = np.array([[p[0], p[1], 0.03] for pair in pairs for p in pair],
                       dtype=np.float32).T
        self.vis[name].set_object(g.LineSegments(g.PointsGeometry(xyz),
                                                 g.LineBasicMaterial(color=colour)))

    def top_down(self, centre: tuple[float, float], height_m: float = 12.0) -> None:
        """Look straight down on ``centre`` (the orbit target is the origin: shift the scene)."""
        import meshcat.transformations as tf

        self.vis.set_transform(tf.translation_matrix([-centre[0], -centre[1], 0.0]))
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, height_m, 1e-4])


def choice_panel_image(choice: dict[str, object]) -> NDArray[np.uint8]:
    """The panel's picture (BGR): the explanation, wrapped, then the ranking's rows. Drawn
    upside down: the floor texture's row 0 lies at the map's south edge (STACK_NOTES)."""
    width, height = PANEL_PX
    image = np.full((height, width, 3), 32, dtype=np.uint8)
    lines = textwrap.wrap(str(choice.get("explanation", "")), 60)
    ranking = choice.get("ranking") or []
    assert isinstance(ranking, list)
    lines += ["", "seat      class       score  verdict"]
    for row in ranking[:PANEL_RANKING_ROWS]:
        landmark = row.get("landmark_id")
        score = row.get("score")
        lines.append(f"{'L' + str(landmark) if landmark is not None else row.get('id'):<9} "
                     f"{row.get('class', '')!s:<11} "
                     f"{'-' if score is None else format(score, '.2f'):>5}  "
                     f"{row.get('verdict', '')}"[:70])
    for k, line in enumerate(lines):
        cv2.putText(image, line, (16, 34 + 30 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.62,
                    (255, 255, 255), 1, cv2.LINE_AA)
    return np.ascontiguousarray(image[::-1])


def _ellipse(mean: NDArray[np.float64], covariance: NDArray[np.float64], points: int = 32
             ) -> list[NDArray[np.float64]]:
    values, vectors = np.linalg.eigh(np.asarray(covariance, dtype=np.float64)[:2, :2])
    radii = np.sqrt(np.maximum(values, 0.0) * ELLIPSE_CHI2)
    angles = np.linspace(0, 2 * math.pi, points, endpoint=False)
    circle = np.stack([np.cos(angles) * radii[0], np.sin(angles) * radii[1]], axis=1)
    return [np.asarray(mean[:2]) + vectors @ c for c in circle]
