"""The parameter table: the study's answer for a robot controller, and its lookup.

A table holds, per robot (diameter, safety margin), the step sizes in
increasing order and for each step size the chosen ``(lambda, eta)`` with its
objectives and the whole Pareto set it was chosen from.
:meth:`ParameterTable.lookup` interpolates ``(lambda, eta)`` linearly in the
step size. The JSON document (parse, validate, seal, dump) is
:mod:`vopf_runtime.codec`; the format is described field by field in
``docs/runtime.md``.

Standard library only.
"""

from __future__ import annotations

import math
import numbers
from bisect import bisect_left, bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from .errors import TableError
from .escape import EscapeSpec
from .kinematics import Unicycle
from .memory import Memory
from .noise import Noise

__all__ = [
    "DIAMETER_RTOL",
    "PARAMETERS",
    "POLICIES",
    "SCHEMA_VERSION",
    "EscapeSpec",
    "Generator",
    "ParameterTable",
    "Params",
    "ParetoPoint",
    "RobotEntry",
    "Smoothing",
    "StepLevel",
    "TableError",
]

SCHEMA_VERSION = "1.3.0"
"""The newest format version this module writes; it reads every ``1.x.y``.

1.3 added the optional ``robots[i].memory`` (the disc memory the entry was trained
with, :class:`~vopf_runtime.memory.Memory`). A table is stamped with the oldest
version that holds its content (:func:`schema_version_for`): one without a memory
is 1.2.0, readable by 1.2 readers. 1.2 added the optional ``robots[i].margin``,
``robots[i].keep`` and ``robots[i].noise`` (the clearance an entry was trained to
keep, the clearance its controller keeps, and the noise it was trained under),
``robots[i].kinematics``
(the robot model it was trained for: a unicycle's limits), the ``smoothing``
record and ``steps[j].undetermined``. 1.1 gave ``robots[i].escape`` of kind
``"boundary-following"`` its options (:mod:`vopf_runtime.escape`); 1.0 had
reserved the object.
"""

SCHEMA_MAJOR = 1
SCHEMA_MINOR = 3


def schema_version_for(robots: Sequence[Mapping[str, Any]]) -> str:
    """The oldest schema version that holds a table with these ``robots`` entries (JSON)."""
    return SCHEMA_VERSION if any(r.get("memory") is not None for r in robots) else "1.2.0"


PARAMETERS = ("lambda", "eta")
"""The tuned parameters, as named in ``steps[j].undetermined`` (schema 1.2)."""

POLICIES = ("min-F", "knee", "safest", "manual")
"""How the chosen point of each step level was picked from its Pareto set."""

DIAMETER_RTOL = 1e-9
"""Relative tolerance under which a requested diameter equals a table entry's."""

_INF = math.inf
_DIAMETER_CACHE = 256  # diameters remembered per table by lookup(), the table's own first


# --- the table's records ------------------------------------------------------


@dataclass(frozen=True)
class ParetoPoint:
    """One non-dominated candidate: ``lam``, ``eta`` and its objectives d, alphapath."""

    lam: float
    eta: float
    d: float
    alphapath: float

    def to_json(self) -> dict[str, float]:
        return {"lambda": self.lam, "eta": self.eta, "d": self.d, "alphapath": self.alphapath}


@dataclass(frozen=True)
class StepLevel:
    """The chosen ``(lam, eta)`` at one step size [m], and the Pareto set it came from.

    ``undetermined`` (schema 1.2): the parameters (names from :data:`PARAMETERS`)
    the objectives left open at this level, see :class:`Smoothing`; empty if none.
    """

    step_size: float
    lam: float
    eta: float
    d: float
    alphapath: float
    pareto: tuple[ParetoPoint, ...]
    undetermined: tuple[str, ...] = ()

    @property
    def chosen(self) -> ParetoPoint:
        return ParetoPoint(self.lam, self.eta, self.d, self.alphapath)

    def to_json(self) -> dict[str, Any]:
        return {
            "step_size": self.step_size,
            "lambda": self.lam,
            "eta": self.eta,
            "d": self.d,
            "alphapath": self.alphapath,
            **({"undetermined": list(self.undetermined)} if self.undetermined else {}),
            "pareto": [p.to_json() for p in self.pareto],
        }


@dataclass(frozen=True)
class RobotEntry:
    """The step levels tuned for one robot diameter [m] at one safety margin [m].

    ``safety_margin`` is eq. 5's margin, the one the objective d measures against.
    ``margin`` [m] is the surface clearance a run had to keep in training to count
    as a success (0: any collision-free arrival); ``keep`` [m] the clearance the
    controller keeps: it plans with every sensed obstacle grown by ``keep``
    (docs/model.md); ``noise`` the sensing and pose noise it was trained under
    (``None``: exact sensing). All three are schema 1.2; a 1.1 entry has 0, 0, None.
    ``kinematics`` (schema 1.2) the robot model it was trained for: a
    :class:`~vopf_runtime.kinematics.Unicycle`, or ``None`` for the holonomic point.
    ``memory`` (schema 1.3) the disc memory its rollouts planned with
    (:class:`~vopf_runtime.memory.Memory`; ``None``: each step's discs), which a
    :class:`~vopf_runtime.Controller` takes unless told otherwise.
    """

    robot_diameter: float
    safety_margin: float
    steps: tuple[StepLevel, ...]
    escape: EscapeSpec | None = None
    margin: float = 0.0
    keep: float = 0.0
    noise: Noise | None = None
    kinematics: Unicycle | None = None
    memory: Memory | None = None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "robot_diameter": self.robot_diameter,
            "safety_margin": self.safety_margin,
            "steps": [s.to_json() for s in self.steps],
        }
        if self.escape is not None:
            out["escape"] = self.escape.to_json()
        if self.margin or self.keep:
            out["margin"] = self.margin
            out["keep"] = self.keep
        if self.noise is not None:
            out["noise"] = noise_to_json(self.noise)
        if self.kinematics is not None:
            out["kinematics"] = self.kinematics.to_json()
        if self.memory is not None:
            out["memory"] = memory_to_json(self.memory)
        return out


def memory_to_json(memory: Memory) -> dict[str, Any]:
    """A table's ``memory`` object: ``depth``, ``gate``, ``forget`` and ``pose_gain``."""
    return {
        "depth": memory.depth,
        "gate": memory.gate,
        "forget": memory.forget,
        "pose_gain": memory.pose_gain,
    }


def noise_to_json(noise: Noise) -> dict[str, Any]:
    """A table's ``noise`` object: ``range_sigma``, ``dropout``, ``pose_sigma`` and ``seed``."""
    return {
        "range_sigma": noise.range_sigma,
        "dropout": noise.dropout,
        "pose_sigma": noise.pose_sigma,
        "seed": noise.seed,
    }


@dataclass(frozen=True)
class Generator:
    """What made the table: package and version, study configuration hash, seed, how."""

    package: str
    version: str
    config_sha256: str
    seed: int | None
    description: str

    def to_json(self) -> dict[str, Any]:
        return {
            "package": self.package,
            "version": self.version,
            "config_sha256": self.config_sha256,
            "seed": self.seed,
            "description": self.description,
        }


@dataclass(frozen=True)
class Smoothing:
    """How the chosen points were smoothed in the step size (schema 1.2).

    At each step level the export kept the points within ``tolerance`` (relative,
    on the policy's own criterion) of the policy's choice and picked among them
    the chain of least jump between neighbouring levels. A parameter is listed
    in a level's ``undetermined`` when those points span more than
    ``undetermined_span`` of its range in the entry (log scale for eta).
    """

    tolerance: float
    undetermined_span: float

    def to_json(self) -> dict[str, float]:
        return {"tolerance": self.tolerance, "undetermined_span": self.undetermined_span}


class Params(NamedTuple):
    """The parameters for one step size, from :meth:`ParameterTable.lookup`.

    ``robot_diameter`` is the diameter of the table entry used (the nearest no
    smaller than the one asked for); ``extrapolated`` is True when
    ``step_size`` lies outside the entry's step levels and the end level's
    values were taken.
    """

    lam: float
    eta: float
    step_size: float
    robot_diameter: float
    extrapolated: bool


class _Levels(NamedTuple):
    """One robot's step levels as flat tuples, for :meth:`ParameterTable.lookup`."""

    steps: tuple[float, ...]
    lams: tuple[float, ...]
    etas: tuple[float, ...]
    diameter: float


@dataclass(frozen=True)
class ParameterTable:
    """A validated parameter table (see :func:`load_table`); immutable.

    Equality compares every field of the document, ``created`` included.
    """

    schema_version: str
    policy: str
    generator: Generator
    created: str
    robots: tuple[RobotEntry, ...]
    content_sha256: str
    smoothing: Smoothing | None = None
    _levels: tuple[_Levels, ...] = field(init=False, repr=False, compare=False)
    _diameters: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _by_diameter: dict[float, _Levels] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        levels = tuple(
            _Levels(
                tuple(s.step_size for s in r.steps),
                tuple(s.lam for s in r.steps),
                tuple(s.eta for s in r.steps),
                r.robot_diameter,
            )
            for r in self.robots
        )
        object.__setattr__(self, "_levels", levels)
        object.__setattr__(self, "_diameters", tuple(r.robot_diameter for r in self.robots))
        object.__setattr__(self, "_by_diameter", {lv.diameter: lv for lv in levels})

    # -- robots ---------------------------------------------------------------

    @property
    def diameters(self) -> tuple[float, ...]:
        """The robot diameters the table holds [m], increasing."""
        return self._diameters

    def robot_index(self, robot_diameter: float | None = None) -> int:
        """Index of the entry for ``robot_diameter`` [m]: the nearest no smaller.

        A diameter within :data:`DIAMETER_RTOL` of an entry's takes that entry.
        ``None`` is allowed only when the table holds one robot. Raises
        :class:`TableError` when no entry is large enough, ``ValueError`` for a
        diameter that is not a finite number > 0.
        """
        if robot_diameter is None:
            if len(self._diameters) == 1:
                return 0
            raise TableError(
                f"lookup(): `robot_diameter` is required: the table holds "
                f"{len(self._diameters)} robots (diameters {_fmt_list(self._diameters)} m)",
                field="robots",
            )
        dia = _real_arg("lookup()", "robot_diameter", robot_diameter)
        if not (0.0 < dia < _INF):
            raise ValueError(f"lookup(): `robot_diameter` must be a finite number > 0; got {dia!r}")
        diameters = self._diameters
        i = bisect_left(diameters, dia / (1.0 + DIAMETER_RTOL))
        if i == len(diameters):
            raise TableError(
                f"lookup(): no robot entry with a diameter >= {dia!r} m: the largest in the "
                f"table is {diameters[-1]!r} m (diameters {_fmt_list(diameters)} m)",
                field="robots",
            )
        return i

    def robot(self, robot_diameter: float | None = None) -> RobotEntry:
        """The entry used for ``robot_diameter`` (see :meth:`robot_index`)."""
        return self.robots[self.robot_index(robot_diameter)]

    def levels(self, robot_diameter: float | None = None) -> tuple[tuple[float, float, float], ...]:
        """The entry's step levels as rows ``(step_size, lam, eta)``, for the study's kernel.

        ``vopf_study.simulate(..., levels=table.levels(D))`` interpolates them
        at each move as :meth:`lookup` does (:func:`vopf_runtime.policy.interpolate`).
        """
        steps, lams, etas, _ = self._levels[self.robot_index(robot_diameter)]
        return tuple(zip(steps, lams, etas, strict=True))

    # -- lookup ---------------------------------------------------------------

    def lookup(self, step_size: float, robot_diameter: float | None = None) -> Params:
        """``(lam, eta)`` for ``step_size`` [m], for the robot of ``robot_diameter`` [m].

        Linear interpolation between the neighbouring step levels; at a level,
        exactly that level's values. Outside the levels' range the end level's
        values, with ``extrapolated=True``. Raises ``ValueError`` for a step
        size that is not a finite number > 0, :class:`TableError` as
        :meth:`robot_index` does.
        """
        if type(robot_diameter) is float:
            levels = self._by_diameter.get(robot_diameter)
            if levels is None:
                levels = self._levels[self.robot_index(robot_diameter)]
                if len(self._by_diameter) < _DIAMETER_CACHE:  # remember this diameter's entry
                    self._by_diameter[robot_diameter] = levels
        elif robot_diameter is None and len(self._levels) == 1:
            levels = self._levels[0]
        else:
            levels = self._levels[self.robot_index(robot_diameter)]
        # _interpolate(levels, step_size), inlined: this is the hot path of a controller
        s = step_size
        if type(s) is not float or not 0.0 < s < _INF:
            s = _step_arg(s)
        steps, lams, etas, diameter = levels
        i = bisect_right(steps, s)
        if i == 0:
            return _new_params(Params, (lams[0], etas[0], s, diameter, True))
        if i == len(steps):
            return _new_params(Params, (lams[-1], etas[-1], s, diameter, s > steps[-1]))
        s0 = steps[i - 1]
        t = (s - s0) / (steps[i] - s0)
        l0 = lams[i - 1]
        e0 = etas[i - 1]
        return _new_params(
            Params, (l0 + t * (lams[i] - l0), e0 + t * (etas[i] - e0), s, diameter, False)
        )

    # -- serialisation ----------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        """The table as a JSON document (plain dicts and lists), in schema order."""
        return {
            "schema_version": self.schema_version,
            "generator": self.generator.to_json(),
            "created": self.created,
            "content_sha256": self.content_sha256,
            "policy": self.policy,
            **({"smoothing": self.smoothing.to_json()} if self.smoothing is not None else {}),
            "robots": [r.to_json() for r in self.robots],
        }


_new_params = tuple.__new__


def _interpolate(levels: _Levels, step_size: float) -> Params:
    s = step_size
    if type(s) is not float or not 0.0 < s < _INF:  # one test on the fast path
        s = _step_arg(s)
    steps, lams, etas, diameter = levels
    i = bisect_right(steps, s)
    if i == 0:
        return _new_params(Params, (lams[0], etas[0], s, diameter, True))
    if i == len(steps):
        return _new_params(Params, (lams[-1], etas[-1], s, diameter, s > steps[-1]))
    s0 = steps[i - 1]
    t = (s - s0) / (steps[i] - s0)
    l0 = lams[i - 1]
    e0 = etas[i - 1]
    return _new_params(
        Params, (l0 + t * (lams[i] - l0), e0 + t * (etas[i] - e0), s, diameter, False)
    )


def _step_arg(s: Any) -> float:
    """The step size as a float, or ``ValueError``: the slow path of :func:`_interpolate`."""
    try:
        ok = type(s) is not bool and 0.0 < s < _INF
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"lookup(): `step_size` must be a finite number > 0 [m]; got {s!r}")
    return float(s)


def _real_arg(where: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where}: `{name}` must be a number; got {value!r}")
    return float(value)


def _fmt_list(xs: Sequence[float]) -> str:
    return "[" + ", ".join(f"{x:g}" for x in xs) + "]"
