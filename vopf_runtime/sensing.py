"""What the robot senses: discs within range, or a 2-D lidar scan.

An unknown environment means the robot knows only what it senses at each step.

* ``disc`` sensing: the obstacles whose surface is within the sensing range.
* ``lidar`` sensing: a planar scan of ``beams`` rays, ``resolution`` [rad] apart,
  ray-cast against the disc obstacles with occlusion (each ray stops at the
  first surface); every ray that hits within ``max_range`` [m] gives a point
  obstacle (radius 0) at the hit, which is fed to the law.

The scan here is scalar Python over ``math``; :mod:`vopf_study` compiles the
same functions with numba to simulate the sensor in its rollouts. A robot's
real lidar replaces :func:`lidar_ranges` in a controller: :func:`scan_to_points`
turns its scan into the world-frame points the controller takes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, MutableSequence, Sequence
from dataclasses import dataclass

from . import _checks

FULL, DISC, LIDAR = 0, 1, 2
SENSOR_NAMES = ("full", "disc", "lidar")

SENSING_RANGE_DEFAULT = 2.0  # [m]
# A common indoor 2-D lidar (an RPLIDAR A1-class scanner): 360 beams 1 degree apart, 12 m.
LIDAR_BEAMS_DEFAULT = 360
LIDAR_RESOLUTION_DEFAULT = math.radians(1.0)  # [rad]
LIDAR_RANGE_DEFAULT = 12.0  # [m]


@dataclass(frozen=True)
class Sensor:
    """How the robot senses obstacles: ``kind`` is ``"full"``, ``"disc"`` or ``"lidar"``.

    ``range`` [m] is the sensing range (disc) or the lidar's maximum range;
    ``beams`` and ``resolution`` [rad] describe the lidar's scan, centred on the
    robot's heading (a full circle by default, where the heading does not matter).
    ``"full"`` is the paper's setting: every obstacle is known.
    """

    kind: str = "full"
    range: float = SENSING_RANGE_DEFAULT
    beams: int = LIDAR_BEAMS_DEFAULT
    resolution: float = LIDAR_RESOLUTION_DEFAULT

    def __post_init__(self) -> None:
        where = "Sensor"
        if self.kind not in SENSOR_NAMES:
            raise ValueError(
                f"{where}: `kind` must be one of {list(SENSOR_NAMES)}; got {self.kind!r}"
            )
        object.__setattr__(self, "range", _checks.positive(where, "range", self.range))
        if isinstance(self.beams, bool) or not isinstance(self.beams, int) or self.beams < 1:
            raise ValueError(f"{where}: `beams` must be an integer >= 1; got {self.beams!r}")
        res = _checks.positive(where, "resolution", self.resolution)
        if res * self.beams > 2.0 * math.pi * (1.0 + 1e-12):
            raise ValueError(
                f"{where}: `beams` x `resolution` must not exceed a full circle (2 pi rad); "
                f"got {self.beams} x {res!r} = {self.beams * res!r} rad"
            )
        object.__setattr__(self, "resolution", res)

    @classmethod
    def full(cls) -> Sensor:
        return cls("full")

    @classmethod
    def disc(cls, range: float = SENSING_RANGE_DEFAULT) -> Sensor:
        return cls("disc", range=range)

    @classmethod
    def lidar(
        cls,
        beams: int = LIDAR_BEAMS_DEFAULT,
        resolution: float = LIDAR_RESOLUTION_DEFAULT,
        range: float = LIDAR_RANGE_DEFAULT,
    ) -> Sensor:
        return cls("lidar", range=range, beams=beams, resolution=resolution)

    @property
    def code(self) -> int:
        return SENSOR_NAMES.index(self.kind)

    @property
    def fov(self) -> float:
        """Field of view [rad]: beams x resolution."""
        return self.beams * self.resolution


def surface_distance(qx: float, qy: float, ox: float, oy: float, radius: float) -> float:
    """Distance from ``(qx, qy)`` to the surface of a disc [m]: the arithmetic of eq. 2's rho."""
    dx = qx - ox
    dy = qy - oy
    return math.sqrt(dx * dx + dy * dy) - radius


def scan_start(heading: float, beams: int, resolution: float) -> float:
    """Angle of beam 0 [rad]: the scan is centred on ``heading``; a full circle starts at 0."""
    if beams * resolution >= 2.0 * math.pi * (1.0 - 1e-12):
        return 0.0
    return heading - 0.5 * (beams - 1) * resolution


def ray_disc(
    qx: float, qy: float, ux: float, uy: float, ox: float, oy: float, radius: float
) -> float:
    """Distance along the unit ray ``q + t u`` to the surface of a disc, or ``inf`` [m].

    A ray from inside the disc hits at 0.
    """
    dx = ox - qx
    dy = oy - qy
    c2 = dx * dx + dy * dy
    r2 = radius * radius
    if c2 <= r2:
        return 0.0
    b = ux * dx + uy * dy
    if b <= 0.0:
        return math.inf
    disc = b * b - (c2 - r2)
    if disc < 0.0:
        return math.inf
    t = b - math.sqrt(disc)
    return t if t > 0.0 else 0.0


def beam_directions(
    start: float, resolution: float, ux: MutableSequence[float], uy: MutableSequence[float]
) -> None:
    """Fill ``(ux[b], uy[b])``: the unit vector of beam b, at ``start + b * resolution`` [rad]."""
    for b in range(len(ux)):
        angle = start + b * resolution
        ux[b] = math.cos(angle)
        uy[b] = math.sin(angle)


def lidar_ranges(
    qx: float,
    qy: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    start: float,
    resolution: float,
    max_range: float,
    ux: Sequence[float],
    uy: Sequence[float],
    ranges: MutableSequence[float],
) -> None:
    """Ray-cast a scan of ``len(ranges)`` beams from ``(qx, qy)``; fill ``ranges`` [m].

    Beam b points at ``start + b * resolution``, along ``(ux[b], uy[b])`` from
    :func:`beam_directions`. ``ranges[b]`` is the distance to
    the first surface among ``obstacles[:n_obstacles]`` (discs ``(x, y, r)``)
    along beam b, or ``inf`` beyond ``max_range``. Each disc is tested only on the
    beams inside the angle it subtends (plus one on either side), so a scan costs
    little more than the beams that hit.
    """
    beams = len(ranges)
    for b in range(beams):
        ranges[b] = math.inf
    full = beams * resolution >= 2.0 * math.pi * (1.0 - 1e-12)
    for i in range(n_obstacles):
        row = obstacles[i]
        ox = row[0]
        oy = row[1]
        r = row[2]
        dx = ox - qx
        dy = oy - qy
        c2 = dx * dx + dy * dy
        reach = max_range + r
        if c2 > reach * reach:
            continue
        c = math.sqrt(c2)
        if c <= r:
            for b in range(beams):
                ranges[b] = 0.0
            return
        half = math.asin(r / c)
        rel = math.atan2(dy, dx) - start
        rel -= 2.0 * math.pi * math.floor(rel / (2.0 * math.pi))  # in [0, 2 pi)
        if full:
            b_lo = int(math.floor((rel - half) / resolution)) - 1
            b_hi = int(math.ceil((rel + half) / resolution)) + 1
            for bb in range(b_lo, b_hi + 1):
                _cast(qx, qy, ox, oy, r, bb % beams, ux, uy, max_range, ranges)
        else:
            for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
                b_lo = max(0, int(math.floor((rel + shift - half) / resolution)) - 1)
                b_hi = min(beams - 1, int(math.ceil((rel + shift + half) / resolution)) + 1)
                for b in range(b_lo, b_hi + 1):
                    _cast(qx, qy, ox, oy, r, b, ux, uy, max_range, ranges)


def _cast(
    qx: float,
    qy: float,
    ox: float,
    oy: float,
    r: float,
    b: int,
    ux: Sequence[float],
    uy: Sequence[float],
    max_range: float,
    ranges: MutableSequence[float],
) -> None:
    """Cast beam ``b`` at one disc; keep the nearer hit within ``max_range``."""
    t = ray_disc(qx, qy, ux[b], uy[b], ox, oy, r)
    if t < ranges[b] and t <= max_range:
        ranges[b] = t


def scan_to_points(
    x: float,
    y: float,
    heading: float,
    angle_min: float,
    angle_increment: float,
    ranges: Iterable[float],
    range_max: float,
    *,
    range_min: float = 0.0,
) -> list[tuple[float, float]]:
    """A planar scan's returns as world-frame points ``(x, y)`` [m], in beam order.

    The scan is taken from ``(x, y)`` [m] with the sensor pointing at ``heading``
    [rad] (world frame, counter-clockwise from +x); beam ``i`` points at
    ``heading + angle_min + i * angle_increment`` [rad] and returned
    ``ranges[i]`` [m], as in a ROS ``sensor_msgs/LaserScan`` (whose
    ``angle_min``, ``angle_increment``, ``ranges``, ``range_min`` and
    ``range_max`` these are). Feed the points to
    :meth:`vopf_runtime.Controller.step` as obstacles: each is a point obstacle
    (radius 0), as the study's lidar sensor makes them.

    A range is a return iff ``range_min <= range <= range_max``; NaN and
    infinities (REP 117: an erroneous reading, nothing within range, or a
    target too close to measure) are no return and skipped, as is a finite
    range outside ``[range_min, range_max]``. A negative finite range, a
    non-number, or a bad pose or scan description raises ``ValueError``
    naming it (``ranges[i]``). A sensor mounted off the robot's centre gives
    ``(x, y)`` and ``heading`` of the sensor, not of the robot.

    The arithmetic is the study's: the point of beam ``i`` is ``x + r *
    cos(a)``, ``y + r * sin(a)`` with ``a = (heading + angle_min) + i *
    angle_increment``, so a scan laid out as :func:`scan_start` and
    :func:`beam_directions` lay out the kernel's gives its hits bit for bit.
    """
    where = "scan_to_points()"
    qx = _checks.finite(where, "x", x)
    qy = _checks.finite(where, "y", y)
    start = _checks.finite(where, "heading", heading) + _checks.finite(
        where, "angle_min", angle_min
    )
    increment = _checks.finite(where, "angle_increment", angle_increment)
    top = _checks.positive(where, "range_max", range_max)
    bottom = _checks.non_negative(where, "range_min", range_min)
    if bottom > top:
        raise ValueError(
            f"{where}: `range_min` must be <= `range_max`; got range_min {bottom!r} > "
            f"range_max {top!r}"
        )
    if isinstance(ranges, (str, bytes)):
        raise ValueError(f"{where}: `ranges` must be a sequence of numbers [m]; got {ranges!r:.80}")
    try:
        values = list(ranges)
    except Exception:
        raise ValueError(
            f"{where}: `ranges` must be a sequence of numbers [m]; got {ranges!r:.80}"
        ) from None
    points: list[tuple[float, float]] = []
    cos = math.cos
    sin = math.sin
    for i, value in enumerate(values):
        if type(value) is not float:
            value = _checks._real(where, f"ranges[{i}]", value)
        if not (bottom <= value <= top):
            if value < 0.0 and value > -math.inf:
                raise ValueError(
                    f"{where}: `ranges[{i}]` must be >= 0 [m] (NaN or inf for no return); "
                    f"got {value!r}"
                )
            continue  # NaN, +-inf, or outside [range_min, range_max]: no return
        angle = start + i * increment
        points.append((qx + value * cos(angle), qy + value * sin(angle)))
    return points
