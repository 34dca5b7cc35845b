"""The controller: one move of the virtual-obstacle field per call, tuned by the table.

Each :meth:`Controller.step` looks up ``(lambda, eta)`` for the current step
size, sums the force law of :mod:`vopf_runtime.law` over the obstacles sensed
now, lets the local-minimum escape of :mod:`vopf_runtime.escape` steer (when it
is on) and applies the step rule :func:`vopf_runtime.law.advance`: the very
functions :func:`vopf_study.simulate` compiles, so a robot driven by the
controller with the same sensing follows the path ``simulate`` predicts,
number for number, escape included.

Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Literal, NamedTuple

from . import _checks, monitor
from .errors import TableError
from .escape import (
    ESCAPE_KIND,
    EVENTS,
    FOLLOWING,
    HOMING,
    MODE,
    NORMAL,
    STATE_SIZE,
    Escape,
    credit,
    land,
    reset,
    steer,
)
from .kinematics import Unicycle, cruise, integrate, leash, pace, track
from .law import ARRIVED, MOVED, RHO0_DEFAULT, STALLED, ZETA_DEFAULT, advance, field
from .memory import CAPACITY, TRACK_SIZE, Memory, believe, choose, scratch_size, update
from .policy import CONSTANT, StepPolicy
from .sensing import SENSING_RANGE_DEFAULT, surface_distance
from .table import ParameterTable, Params, RobotEntry, _interpolate

__all__ = ["SENSING_RANGE_DEFAULT", "Command", "Controller", "Mode", "Status", "StepResult"]

Status = Literal["moving", "reached", "stalled", "stuck"]
Mode = Literal["normal", "following", "homing"]
_INF = math.inf


class StepResult(NamedTuple):
    """The outcome of one :meth:`Controller.step`.

    ``position``: the next position [m] (the goal when ``"reached"``, the
    current position when ``"stalled"``); ``lam``, ``eta``: the parameters
    used; ``force``: the total force of eqs. 1-4 at the current position;
    ``status``: ``"moving"``, ``"reached"`` (within one step of the goal: the
    move lands on it), ``"stalled"`` (|F| is 0 or not finite: no move) or
    ``"stuck"`` (the move was made, but the robot has now travelled
    :func:`vopf_runtime.monitor.budget` [m] without coming closer to the goal
    than its best: a run that cannot succeed, where the study's rollout ends;
    a supervisor may stop it and ask a global planner for another way);
    ``clearance``: the smallest surface distance to a sensed obstacle from the
    current position [m] (``inf`` when none is sensed); ``extrapolated``: the
    step size lay outside the table's step levels; ``step_size``: the step size
    used [m]; ``mode``: how this move was made, ``"normal"`` (along F/|F|),
    ``"following"`` (along the obstacles' boundary: the escape from a local
    minimum) or ``"homing"`` (straight for a goal within reach, the escape's
    way out when the segment to the goal is free); ``escapes``: the escape's
    stuck events since the controller's state was last reset (0 with the escape
    off).
    """

    position: tuple[float, float]
    lam: float
    eta: float
    force: tuple[float, float]
    status: Status
    clearance: float
    extrapolated: bool
    step_size: float
    mode: Mode = "normal"
    escapes: int = 0


_new_result = tuple.__new__


class Command(NamedTuple):
    """The outcome of one :meth:`Controller.command`: the unicycle's command for the
    next control period, ``v`` [m/s] and ``omega`` [rad/s], and the field's move it
    tracks (``result.position`` is the target)."""

    v: float
    omega: float
    result: StepResult


def _model(kinematics: Unicycle | None) -> str:
    """The robot model in words, for messages."""
    return "the holonomic model" if kinematics is None else f"the unicycle {kinematics!r}"


def _mode(code: float) -> Mode:
    """The name of the escape's mode ``code`` (:data:`vopf_runtime.escape.MODE`)."""
    if code == FOLLOWING:
        return "following"
    if code == HOMING:
        return "homing"
    return "normal"


def _point(where: str, name: str, value: object) -> tuple[float, float]:
    """:func:`_checks.point`, with any failure of an odd container as a ``ValueError``."""
    try:
        return _checks.point(where, name, value)
    except ValueError:
        raise
    except Exception:
        raise ValueError(f"{where}: `{name}` must be a point (x, y); got {value!r:.80}") from None


class Controller:
    """A reactive planner for one robot, with ``(lambda, eta)`` from a parameter table.

    ``table``: a :class:`~vopf_runtime.ParameterTable`; the entry used is the
    one for diameter ``2 * robot_radius`` [m], the nearest no smaller (see
    :meth:`ParameterTable.robot_index`). ``sensing_range`` [m]: obstacles whose
    surface is farther than this from the robot's centre are ignored (``inf``
    senses all). ``zeta``, ``rho0``: the attraction gain of eq. 1 and the
    distance of influence [m], as in :func:`vopf_study.simulate`.

    ``escape``: the local-minimum escape (:mod:`vopf_runtime.escape`). ``None``
    (the default) does what the table's entry says: its ``escape`` object, of
    kind ``"boundary-following"``, switches it on with the options given, and
    an entry without one leaves it off. ``False`` forces it off and ``True`` on
    (with the entry's options if it has an escape object, else the defaults);
    an :class:`~vopf_runtime.escape.Escape` overrides the entry. Only with
    ``None`` or ``True`` is the entry's object read; an escape kind this runtime
    does not implement then raises :class:`~vopf_runtime.TableError` naming it.

    ``margin`` [m]: the clearance the entry must have been trained to keep
    (:attr:`RobotEntry.margin`); ``None`` (the default) takes the entry's. The
    controller keeps the entry's ``keep`` [m]: every sensed obstacle is grown by it
    before the law, the escape and the landing check see it (docs/model.md). A
    ``margin`` other than the entry's raises :class:`~vopf_runtime.TableError`:
    the entry's gains were tuned for its own.

    With the escape on the controller is stateful: its progress monitor and
    boundary-following mode carry over from one :meth:`step` to the next. The
    state starts afresh (as the study's rollouts start it) on the first step,
    on the first step after a ``"reached"`` one, whenever the goal changes, and
    on :meth:`reset`. Everything is validated here, once; a bad argument raises
    ``ValueError`` naming it, a table without a large enough entry
    :class:`~vopf_runtime.TableError`.

    ``kinematics``: the robot model. ``None`` (the default) takes the entry's
    (:attr:`RobotEntry.kinematics`: a :class:`~vopf_runtime.kinematics.Unicycle`,
    or holonomic when it has none); ``"holonomic"`` or a ``Unicycle`` overrides it,
    and one other than the entry's raises :class:`~vopf_runtime.TableError` (the
    entry's gains were tuned for its own model) unless ``accept_kinematics`` is
    True. A unicycle controller is driven by :meth:`command`, which keeps the
    command ``(v, omega)`` as state for the rate limits; that state starts at rest
    when the escape's does (first command, after ``"reached"``, a new goal,
    :meth:`reset`).

    ``memory``: a :class:`~vopf_runtime.memory.Memory` makes the controller remember
    the discs it is given (disc sensing: ``(x, y, radius)`` rows, world frame) and
    plan among the remembered ones, each centre averaged over the steps it was seen
    (docs/model.md, "Remembering discs: memory"). ``None`` (the default) takes the
    entry's (:attr:`RobotEntry.memory`, schema 1.3: the memory it was trained with;
    none if it has none), ``True`` the entry's or else the defaults, ``False`` none:
    the controller plans among each step's discs. The memory starts afresh when the
    escape's state does.
    Feed it the discs the sensor reports within :attr:`reach` (the study's disc
    sensor reports those), in a steady order.
    """

    __slots__ = (
        "_believed",
        "_driving",
        "_entry",
        "_escape",
        "_goal",
        "_keep",
        "_kinematics",
        "_last",
        "_leader",
        "_led",
        "_levels",
        "_margin",
        "_memory",
        "_n_tracks",
        "_omega",
        "_params",
        "_pred",
        "_progress",
        "_radius",
        "_range",
        "_recalling",
        "_rho0",
        "_state",
        "_stuck_after",
        "_table",
        "_taken",
        "_tick",
        "_tracks",
        "_v",
        "_watch",
        "_watching",
        "_zeta",
    )

    def __init__(
        self,
        table: ParameterTable,
        robot_radius: float,
        *,
        sensing_range: float = SENSING_RANGE_DEFAULT,
        zeta: float = ZETA_DEFAULT,
        rho0: float = RHO0_DEFAULT,
        escape: Escape | bool | None = None,
        margin: float | None = None,
        kinematics: Unicycle | Literal["holonomic"] | None = None,
        accept_kinematics: bool = False,
        memory: Memory | bool | None = None,
    ) -> None:
        where = "Controller()"
        if not isinstance(table, ParameterTable):
            raise ValueError(
                f"{where}: `table` must be a ParameterTable (see vopf_runtime.load_table); "
                f"got {type(table).__name__}"
            )
        self._radius = _checks.positive(where, "robot_radius", robot_radius)
        sensing = _checks._real(where, "sensing_range", sensing_range)
        if not sensing > 0.0:
            raise ValueError(f"{where}: `sensing_range` must be a number > 0 [m]; got {sensing!r}")
        self._range = sensing
        self._zeta = _checks.non_negative(where, "zeta", zeta)
        self._rho0 = _checks.positive(where, "rho0", rho0)
        if not (escape is None or isinstance(escape, (bool, Escape))):
            raise ValueError(
                f"{where}: `escape` must be a vopf_runtime.escape.Escape, True, False or None "
                f"(as the table says); got {escape!r:.80}"
            )
        if not (memory is None or isinstance(memory, (bool, Memory))):
            raise ValueError(
                f"{where}: `memory` must be a vopf_runtime.memory.Memory, True, False or None "
                f"(as the table says); got {memory!r:.80}"
            )
        index = table.robot_index(2.0 * self._radius)
        entry = table.robots[index]
        memory = choose(memory, entry.memory)
        self._memory = memory
        # the disc memory's tracks, preallocated as the kernel's (vopf_runtime.memory)
        self._tracks = [[0.0] * TRACK_SIZE for _ in range(CAPACITY if memory else 0)]
        self._taken = [0.0] * (scratch_size(CAPACITY) if memory else 0)  # update's scratch
        self._n_tracks = 0
        self._tick = 0  # the memory's step counter: moves since it started afresh
        self._recalling: tuple[float, float] | None = None  # the goal the memory is for
        self._pred: tuple[float, float] | None = None  # [m] where the last move leaves it
        self._believed: tuple[float, float] | None = None  # [m] the smoothed pose
        self._entry = entry
        self._table = table
        self._levels = table._levels[index]
        if margin is not None:
            forced = _checks.non_negative(where, "margin", margin)
            if forced != entry.margin:
                raise TableError(
                    f"{where}: `margin` {forced!r} m: the table's entry for diameter "
                    f"{entry.robot_diameter!r} m (robots[{index}]) was trained to keep a margin "
                    f"of {entry.margin!r} m, not {forced!r} m (omit margin to take the entry's, "
                    f"or use a table trained for {forced!r} m)",
                    field=f"robots[{index}].margin",
                )
        self._margin = entry.margin
        self._keep = entry.keep
        trained = entry.kinematics
        model = trained
        if kinematics == "holonomic":
            model = None
        elif isinstance(kinematics, Unicycle):
            model = kinematics
        elif kinematics is not None:
            raise ValueError(
                f"{where}: `kinematics` must be a vopf_runtime.kinematics.Unicycle, "
                f"'holonomic' or None (as the table says); got {kinematics!r:.80}"
            )
        if model != trained and accept_kinematics is not True:
            raise TableError(
                f"{where}: `kinematics`: the table's entry for diameter {entry.robot_diameter!r} "
                f"m (robots[{index}]) was trained for {_model(trained)}, not {_model(model)} "
                f"(omit kinematics to take the entry's, pass accept_kinematics=True to drive "
                f"it anyway, or use a table trained for this model)",
                field=f"robots[{index}].kinematics",
            )
        self._kinematics = model
        self._v = 0.0  # [m/s] the unicycle's command: state for the rate limits
        self._omega = 0.0  # [rad/s]
        self._driving: tuple[float, float] | None = None  # the goal the command is for
        self._leader: tuple[float, float] | None = None  # [m] the point the field moves
        self._led: StepResult | None = None  # the leader's last move
        self._last: list[Sequence[float]] = []  # the last move's grown obstacles (keep > 0)
        chosen: Escape | None = None
        if isinstance(escape, Escape):
            chosen = escape
        elif escape is not False and entry.escape is not None:
            if entry.escape.kind != ESCAPE_KIND:
                raise TableError(
                    f"{where}: the table's entry for diameter {entry.robot_diameter!r} m "
                    f"(robots[{index}]) asks for the escape {entry.escape.kind!r}, which this "
                    f"runtime does not implement: it knows only {ESCAPE_KIND!r} (pass "
                    f"escape=False to drive without an escape)",
                    field=f"robots[{index}].escape.kind",
                )
            chosen = Escape.from_spec(entry.escape, field=f"robots[{index}].escape")
        elif escape is True:
            chosen = Escape()
        self._escape = chosen
        self._params = chosen.params(self._radius, self._keep > 0.0) if chosen is not None else ()
        self._state = [0.0] * STATE_SIZE
        self._goal: tuple[float, float] | None = None  # None: start afresh at the next step
        knobs = chosen if chosen is not None else Escape()
        self._progress = knobs.progress  # [m] the stuck rule (vopf_runtime.monitor)
        self._stuck_after = monitor.budget(knobs.window, knobs.give_up)  # [m]
        self._watch = [0.0] * monitor.STATE_SIZE
        self._watching: tuple[float, float] | None = None  # the goal the watch is for

    # Read-only: validated once, here.
    @property
    def table(self) -> ParameterTable:
        return self._table

    @property
    def entry(self) -> RobotEntry:
        """The table's entry this controller uses (the nearest diameter no smaller)."""
        return self._entry

    @property
    def robot_radius(self) -> float:
        return self._radius

    @property
    def sensing_range(self) -> float:
        return self._range

    @property
    def zeta(self) -> float:
        return self._zeta

    @property
    def rho0(self) -> float:
        return self._rho0

    @property
    def margin(self) -> float:
        """The surface clearance [m] the entry was trained to keep (0: any safe arrival)."""
        return self._margin

    @property
    def keep(self) -> float:
        """The clearance [m] the controller keeps: it plans with every sensed obstacle grown
        by ``keep`` (the law, the escape and the landing check all see the grown discs)."""
        return self._keep

    @property
    def reach(self) -> float:
        """``max(rho0, robot_radius) + keep`` [m]: nothing farther acts on the robot or touches it.

        The study's lidar casts its rays no farther than ``min(lidar range,
        reach)``; pass that as ``range_max`` to
        :func:`vopf_runtime.sensing.scan_to_points` to feed the controller the
        hits the study's rollouts use.
        """
        return (self._rho0 if self._rho0 > self._radius else self._radius) + self._keep

    @property
    def memory(self) -> Memory | None:
        """The disc memory's parameters, or ``None`` without one."""
        return self._memory

    @property
    def believed(self) -> tuple[float, float] | None:
        """With the pose smoothed (a :class:`~vopf_runtime.memory.Memory` whose
        ``pose_gain`` < 1): the position [m] the controller believed the robot was at in
        its last step or command, which its move starts from (the robot moves by
        ``StepResult.position - believed``); ``None`` otherwise (the move starts from
        the position given)."""
        return self._believed

    @property
    def kinematics(self) -> Unicycle | None:
        """The robot model: a :class:`~vopf_runtime.kinematics.Unicycle`, or ``None``
        (holonomic: :meth:`step` moves the robot onto each target)."""
        return self._kinematics

    @property
    def velocity(self) -> tuple[float, float]:
        """The unicycle's last command ``(v, omega)`` [m/s, rad/s] ((0, 0) at rest)."""
        return self._v, self._omega

    @property
    def escape(self) -> Escape | None:
        """The escape's parameters, or ``None`` when it is off."""
        return self._escape

    @property
    def mode(self) -> Mode:
        """The escape's mode after the last step: ``"normal"``, ``"following"`` or ``"homing"``."""
        if self._escape is not None:
            return _mode(self._state[MODE])
        return "normal"

    @property
    def escapes(self) -> int:
        """The escape's stuck events since its state was last reset."""
        return int(self._state[EVENTS]) if self._escape is not None else 0

    def reset(self) -> None:
        """Forget the escape's state: the next :meth:`step` starts afresh, as a new rollout."""
        self._goal = None
        self._state = [0.0] * STATE_SIZE
        self._watching = None
        self._last = []
        self._driving = None
        self._leader = None
        self._led = None
        self._v = 0.0
        self._omega = 0.0
        self._recalling = None
        self._believed = None

    def __repr__(self) -> str:
        return (
            f"Controller(robot_radius={self._radius!r}, entry diameter "
            f"{self._entry.robot_diameter!r} m, sensing_range={self._range!r}, "
            f"zeta={self._zeta!r}, rho0={self._rho0!r}, escape={self._escape!r}, "
            f"margin={self._margin!r}, keep={self._keep!r}, kinematics={self._kinematics!r}, "
            f"memory={self._memory!r}, "
            f"table {self._table.content_sha256[:12]})"
        )

    def params(self, step_size: float) -> Params:
        """The table's ``(lam, eta)`` for ``step_size`` [m] for this robot."""
        return _interpolate(self._levels, step_size)

    def sense(
        self, position: Sequence[float], obstacles: Iterable[Sequence[float]]
    ) -> list[tuple[float, float, float]]:
        """The obstacles sensed from ``position`` as ``(x, y, radius)`` discs.

        Each obstacle is ``(x, y)`` (a point, as a lidar hit) or ``(x, y,
        radius)``; those whose surface is farther than ``sensing_range`` are
        dropped; each comes back as a float triple ``(x, y, radius)``. Raises
        ``ValueError`` naming a malformed obstacle.
        """
        qx, qy = _point("Controller.sense()", "position", position)
        rows = self._sense("Controller.sense()", qx, qy, obstacles)
        return [(float(r[0]), float(r[1]), float(r[2])) for r in rows]

    def _sense(
        self,
        where: str,
        qx: float,
        qy: float,
        obstacles: Iterable[Sequence[float]],
        grow: float = 0.0,
    ) -> list[Sequence[float]]:
        """The sensed rows, each grown by ``grow`` [m] (the kept clearance); a fast pass, and
        on any anomaly the careful one that names it."""
        if type(obstacles) is not list and type(obstacles) is not tuple:
            try:
                obstacles = list(obstacles)
            except Exception:
                raise ValueError(
                    f"{where}: `obstacles` must be a sequence of (x, y) points or (x, y, radius) "
                    f"discs; got {obstacles!r:.80}"
                ) from None
        reach = self._range
        sensed: list[Sequence[float]] = []
        append = sensed.append
        sqrt = math.sqrt
        total = 0.0  # non-finite iff some coordinate is (or a distance overflowed)
        negative = False
        try:
            for row in obstacles:
                if len(row) == 3:
                    x, y, r = row
                    dx = qx - x
                    dy = qy - y
                    rho = sqrt(dx * dx + dy * dy) - r
                    if r < 0.0:
                        negative = True
                    if rho <= reach:
                        append(row if grow == 0.0 else (x, y, r + grow))
                else:
                    x, y = row
                    dx = qx - x
                    dy = qy - y
                    rho = sqrt(dx * dx + dy * dy)
                    if rho <= reach:
                        append((x, y, grow))
                total += rho
        except Exception:  # a malformed row: let the careful pass name it
            return self._sense_checked(where, qx, qy, obstacles, grow)
        if negative or total - total != 0.0:
            return list(self._sense_checked(where, qx, qy, obstacles, grow))
        return sensed

    def _sense_checked(
        self,
        where: str,
        qx: float,
        qy: float,
        obstacles: Iterable[Sequence[float]],
        grow: float = 0.0,
    ) -> list[Sequence[float]]:
        reach = self._range
        sensed: list[Sequence[float]] = []
        for i, row in enumerate(obstacles):
            try:
                n = len(row)
            except Exception:
                raise ValueError(
                    f"{where}: `obstacles[{i}]` must be (x, y) or (x, y, radius); got {row!r:.80}"
                ) from None
            if n != 2 and n != 3:
                raise ValueError(
                    f"{where}: `obstacles[{i}]` must be (x, y) or (x, y, radius); got {n} values"
                )
            try:
                x, y, r = row if n == 3 else (*row, 0.0)
            except Exception:
                raise ValueError(
                    f"{where}: `obstacles[{i}]` must be (x, y) or (x, y, radius); got {row!r:.80}"
                ) from None
            x = _checks.finite(where, f"obstacles[{i}][0]", x)
            y = _checks.finite(where, f"obstacles[{i}][1]", y)
            r = _checks.finite(where, f"obstacles[{i}][2]", r)
            dx = qx - x
            dy = qy - y
            rho = math.sqrt(dx * dx + dy * dy) - r
            if not (math.isfinite(rho) and r >= 0.0):
                self._bad_obstacle(where, i, x, y, r)
            if rho <= reach:
                sensed.append((x, y, r + grow))
        return sensed

    @staticmethod
    def _bad_obstacle(where: str, i: int, x: float, y: float, r: float) -> None:
        for c, v in enumerate((x, y, r)):
            if not math.isfinite(v):
                raise ValueError(
                    f"{where}: `obstacles[{i}][{c}]` must be a finite number; got {v!r}"
                )
        if r < 0.0:
            raise ValueError(f"{where}: `obstacles[{i}]` radius must be >= 0 [m]; got {r!r}")
        raise ValueError(  # a sum of finite numbers overflowed
            f"{where}: `obstacles[{i}]` is too far away to compute with: ({x!r}, {y!r}, {r!r})"
        )

    def step(
        self,
        position: Sequence[float],
        goal: Sequence[float],
        obstacles: Iterable[Sequence[float]],
        step_size: float | StepPolicy,
    ) -> StepResult:
        """One move of ``step_size`` [m] from ``position`` toward ``goal``.

        ``obstacles`` are what the robot senses now: ``(x, y)`` points or ``(x,
        y, radius)`` discs [m]; those beyond ``sensing_range`` are ignored.
        ``step_size`` is a number [m], or a :class:`vopf_runtime.policy.StepPolicy`
        that picks it from the clearance sensed now, exactly as the study's
        rollouts do (``simulate(..., policy=...)``). With the escape on, the
        move may follow the obstacles' boundary instead of F/|F|
        (``StepResult.mode``), and the escape's state advances by this move.
        Raises ``ValueError`` naming a bad argument (NaN, wrong shapes, a
        negative radius, a step size <= 0); a step that raises changes no state.

        A lidar's returns are points: :func:`vopf_runtime.sensing.scan_to_points`
        turns a scan into them, in beam order.
        """
        where = "Controller.step()"
        try:
            qx, qy = position
            gx, gy = goal
        except Exception:
            qx, qy = _point(where, "position", position)
            gx, gy = _point(where, "goal", goal)
        if type(qx) is not float or type(qy) is not float:
            qx, qy = _point(where, "position", (qx, qy))
        if type(gx) is not float or type(gy) is not float:
            gx, gy = _point(where, "goal", (gx, gy))
        if not (qx - qx == 0.0 and qy - qy == 0.0):
            _point(where, "position", (qx, qy))
        if not (gx - gx == 0.0 and gy - gy == 0.0):
            _point(where, "goal", (gx, gy))
        if type(step_size) is not float and isinstance(step_size, StepPolicy):
            qx, qy, sensed = self._perceive(where, qx, qy, gx, gy, obstacles)
            nearest = _INF
            for row in sensed:
                c = surface_distance(qx, qy, row[0], row[1], row[2])
                if c < nearest:
                    nearest = c
            p = _interpolate(self._levels, step_size.step(nearest, self._radius))
        else:
            try:
                p = _interpolate(self._levels, step_size)
            except ValueError:
                raise ValueError(
                    f"{where}: `step_size` must be a finite number > 0 [m] or a StepPolicy; "
                    f"got {step_size!r}"
                ) from None
            qx, qy, sensed = self._perceive(where, qx, qy, gx, gy, obstacles)
        out = self._move(qx, qy, gx, gy, sensed, p)
        if self._believed is not None:  # the pose smoothed: the move's end is the prediction
            self._pred = out.position
        if out.status == "reached":
            self._recalling = None  # the next step starts afresh, as a new rollout
        return out

    def _perceive(
        self,
        where: str,
        qx: float,
        qy: float,
        gx: float,
        gy: float,
        obstacles: Iterable[Sequence[float]],
    ) -> tuple[float, float, list[Sequence[float]]]:
        """Where the robot believes it is and what the law sees there, from ``(qx, qy)``
        (the localisation's position [m]) and the obstacles placed from it: ``(qx, qy)``
        and the sensed rows or, with the memory, the remembered discs once this step's
        are folded in, each grown by ``keep``; with the pose smoothed as well, the pose
        it believes (:func:`vopf_runtime.memory.believe`) and the discs placed from it."""
        keep = self._keep
        memory = self._memory
        if memory is None:
            return qx, qy, self._sense(where, qx, qy, obstacles, keep)
        sensed = self._sense(where, qx, qy, obstacles)
        recalling = self._recalling
        if recalling is None or recalling[0] != gx or recalling[1] != gy:
            self._n_tracks = 0  # as a rollout starts: nothing remembered
            self._tick = 0
            self._recalling = (gx, gy)
            self._pred = None
        depth, gate, forget, gain = memory.params()
        px = qx
        py = qy
        if gain < 1.0:
            pred = self._pred
            if pred is not None:
                px, py = believe(qx, qy, pred[0], pred[1], gain)
            dx = px - qx
            dy = py - qy
            sensed = [(r[0] + dx, r[1] + dy, r[2]) for r in sensed]
            self._believed = (px, py)
        tracks = self._tracks
        n = update(tracks, self._n_tracks, sensed, len(sensed), px, py, self._tick, depth, gate,
                   forget, self.reach, self._taken)  # fmt: skip
        self._n_tracks = n
        self._tick += 1
        return px, py, [(t[0], t[1], t[2] + keep) for t in tracks[:n]]

    def _move(
        self,
        qx: float,
        qy: float,
        gx: float,
        gy: float,
        sensed: list[Sequence[float]],
        p: Params,
        cruise_step: float = 0.0,
    ) -> StepResult:
        """The field's move from ``(qx, qy)`` among the (grown) ``sensed`` obstacles;
        ``cruise_step`` [m]: a unicycle's leader, credited toward the escape's window
        (:func:`vopf_runtime.escape.credit`)."""
        keep = self._keep
        lam = p[0]
        eta = p[1]
        step = p[2]
        fx, fy, rx, ry, rho_min = field(
            qx, qy, gx, gy, sensed, lam, eta, self._zeta, self._rho0, True
        )
        clear = rho_min + keep  # the sensed surface, not the grown one
        watching = self._watching
        if watching is None or watching[0] != gx or watching[1] != gy:
            monitor.start(self._watch, math.hypot(gx - qx, gy - qy))  # as a rollout starts
            self._watching = (gx, gy)
        if self._escape is None:
            x, y, outcome = advance(qx, qy, gx, gy, fx, fy, step)
            status = self._status(outcome, x, y, gx, gy, step)
            return _new_result(
                StepResult,
                ((x, y), lam, eta, (fx, fy), status, clear, p[4], step, "normal", 0),
            )
        state = self._state
        last = self._goal
        if last is None or last[0] != gx or last[1] != gy:
            reset(state, math.hypot(gx - qx, gy - qy))  # as a rollout starts
            self._goal = (gx, gy)
            self._last = []
        reach = (self._rho0 if self._rho0 > self._radius else self._radius) + keep
        if cruise_step > 0.0:
            credit(state, step, cruise_step)
        dx, dy = steer(
            state, self._params, qx, qy, gx, gy, fx, fy, rx, ry, rho_min, step,
            sensed, len(sensed), reach,
        )  # fmt: skip
        x, y, outcome = advance(qx, qy, gx, gy, dx, dy, step)
        if outcome == MOVED:
            # a unicycle's leader backs out; a holonomic robot in normal mode slides
            back_out = self._kinematics is not None
            slide = not back_out and state[MODE] == NORMAL
            radius = self._radius
            x, y = land(qx, qy, x, y, sensed, len(sensed), radius, back_out, slide)
            if keep > 0.0 and self._last:  # nor into what it sensed at the move before
                x, y = land(qx, qy, x, y, self._last, len(self._last), radius, back_out, slide)
        if keep > 0.0:
            self._last = sensed
        if outcome == ARRIVED:
            self._goal = None  # the next step starts afresh, as a new rollout
        status = self._status(outcome, x, y, gx, gy, step)
        mode = _mode(state[MODE])
        out = ((x, y), lam, eta, (fx, fy), status, clear, p[4], step, mode)
        return _new_result(StepResult, (*out, int(state[EVENTS])))

    def command(
        self,
        pose: Sequence[float],
        goal: Sequence[float],
        obstacles: Iterable[Sequence[float]],
        speed: StepPolicy | None = None,
    ) -> Command:
        """The unicycle's command ``(v, omega)`` for the next control period, and the move
        of the field it tracks.

        ``pose`` is ``(x, y, theta)`` [m, m, rad]; ``goal`` and ``obstacles`` are as in
        :meth:`step`. The field's target is the move :meth:`step` would make (escape
        and landing check included) at the step size the robot covers in one period at
        its current speed (:func:`vopf_runtime.kinematics.pace`, at least the table's
        smallest step level); :func:`vopf_runtime.kinematics.track` turns it into the
        command, within the limits of :attr:`kinematics`, at the commanded speed
        (``speed``: ``None`` is ``v_max``; a :class:`StepPolicy` gives its step per
        period, a clearance one at the clearance sensed now, at most ``v_max``: the
        study's ``simulate(..., kinematics=..., policy=...)``), slower wherever the robot
        could not brake, on its arc, before what it senses. Move the robot by the command
        for one period (:func:`vopf_runtime.kinematics.integrate` is the exact arc) and
        call again. Raises ``ValueError`` for a holonomic controller or a bad argument.
        """
        where = "Controller.command()"
        kin = self._kinematics
        if kin is None:
            raise ValueError(
                f"{where}: this controller is holonomic (its table entry has no unicycle "
                f"`kinematics`): move it with step(), or pass kinematics=Unicycle(...)"
            )
        try:
            x, y, theta = pose
        except Exception:
            raise ValueError(
                f"{where}: `pose` must be (x, y, theta) [m, m, rad]; got {pose!r:.80}"
            ) from None
        qx, qy = _point(where, "pose", (x, y))
        heading = _checks.finite(where, "pose[2]", theta)
        gx, gy = _point(where, "goal", goal)
        if speed is not None and not isinstance(speed, StepPolicy):
            raise ValueError(
                f"{where}: `speed` must be a vopf_runtime.policy.StepPolicy or None (v_max); "
                f"got {speed!r:.80}"
            )
        driving = self._driving
        if driving is None or driving[0] != gx or driving[1] != gy:
            self._v = 0.0  # as a rollout starts: at rest, the leader at the robot
            self._omega = 0.0
            self._driving = (gx, gy)
            self._leader = None
            self._led = None
        qx, qy, sensed = self._perceive(where, qx, qy, gx, gy, obstacles)
        kind = CONSTANT
        nearest = _INF
        slowest = within = 0.0
        fastest = kin.v_max * kin.dt if speed is None else speed.fastest
        if speed is not None and speed.kind != "constant":
            kind = speed.code
            slowest, fastest, within = speed.slowest, speed.fastest, speed.slow_within
        for row in sensed:
            c = surface_distance(qx, qy, row[0], row[1], row[2])
            if c < nearest:
                nearest = c
        dt = kin.dt
        target_speed = cruise(nearest, self._radius, kin.v_max, dt, kind, slowest, fastest, within)
        step = pace(self._v, target_speed, kin.a_max, dt, self._levels[0][0])
        leader = self._leader
        result = self._led
        if leader is None:  # as a rollout starts: the leader at the robot
            leader = (qx, qy)
            result = None
        home = result is not None and result.status == "reached"
        if not home and math.hypot(leader[0] - qx, leader[1] - qy) <= leash(step, self._v):
            params = _interpolate(self._levels, step)
            result = self._move(leader[0], leader[1], gx, gy, sensed, params, target_speed * dt)
            leader = result.position
            home = result.status == "reached"
        assert result is not None  # the first command moves the leader
        self._leader = leader
        self._led = result
        v, omega = track(
            qx, qy, heading, leader[0], leader[1], gx, gy, self._v, self._omega, target_speed,
            kin.v_max, kin.omega_max, kin.a_max, kin.alpha_max, dt, nearest, sensed,
            len(sensed), self._radius,
        )  # fmt: skip
        if self._believed is not None:  # the pose smoothed: the arc commanded predicts it
            ex, ey, _ = integrate(qx, qy, heading, v, omega, dt)
            self._pred = (ex, ey)
        arrived = home and math.hypot(gx - qx, gy - qy) <= step
        if arrived:
            self._driving = None  # the next command starts afresh, at rest
            self._recalling = None
        else:
            self._v = v
            self._omega = omega
            if result.status == "reached":  # the leader is home; the robot is not yet
                result = result._replace(status="moving")
        return Command(v, omega, result)

    def _status(
        self, outcome: int, x: float, y: float, gx: float, gy: float, step: float
    ) -> Status:
        """The move's status; a move that leaves the robot hopeless is ``"stuck"``."""
        if outcome == ARRIVED:
            self._watching = None  # the next step starts afresh, as a new rollout
            return "reached"
        if outcome == STALLED:
            return "stalled"
        dist = math.hypot(gx - x, gy - y)
        if monitor.watch(self._watch, dist, step, self._progress, self._stuck_after):
            return "stuck"
        return "moving"
