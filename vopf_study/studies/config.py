"""Study files: TOML parsed with :mod:`tomllib` into frozen dataclasses.

A study file has a ``[study]`` table naming its ``kind``:

* ``kind = "sweep"`` (sections 3.2 and 3.3): ``[sweep]`` grid settings, a list
  of ``[[case]]`` robots, optionally ``[[sensitivity]]`` variants of a case;
* ``kind = "pareto"`` (section 3.4): ``[pareto]``, ``[nsga]``, ``[grid]``, a
  list of ``[[robot]]``, optionally ``[figure_8]`` and ``[figure_9]``;
* ``kind = "dwa"`` (the DWA peer, docs/peers.md): ``[dwa]`` bounds of its gains, and
  ``[nsga]``, ``[rollout]`` (a unicycle), ``[table]`` and ``[[robot]]`` as a pareto study;

and, for both, ``[scene]`` and ``[objectives]``. docs/studies.md lists every
key. Any defect -- invalid TOML, an unknown key, a wrong type, a value out of
range, a missing required key -- raises :class:`StudyError` whose message names
the file and the key (``case[1].robot_diameter``), what was expected and what
was found.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vopf_runtime.escape import GAP_DEFAULT
from vopf_runtime.kinematics import Unicycle
from vopf_runtime.memory import Memory
from vopf_study.scenes.bundled import bundled_name_of, bundled_names, bundled_sha256

SCHEMA = "vopf-study/1"
KINDS = ("sweep", "pareto", "dwa")
BUILTIN_SCENES = ("paper-figure-1", "paper-figure-2")
PRESETS = ("sec_3_2", "sec_3_4")
WINDOWS = ("influence", "a-to-b", "path")
CROWDINGS = ("objectives+eta", "objectives")
CHOICES = ("baseline", "geometry", "window", "eta", "goal", "margin", "combined")
FIGURES = ("figure_3", "figure_5", "figure_6", "figure_7")
_LABEL = re.compile(r"[A-Za-z0-9_.-]+")


class StudyError(ValueError):
    """A study file that cannot be used; the message names the file and the key."""


# --- the dataclasses ---------------------------------------------------------


@dataclass(frozen=True)
class StudyMeta:
    name: str
    kind: str
    title: str = ""
    section: str = ""
    seed: int = 1


@dataclass(frozen=True)
class SceneConfig:
    """The test case: a built-in scene (with the figure 2 ``offset``), a bundled set or a file.

    A ``file`` with the very bytes of a bundled set is read as that set (``bundled``),
    so that the configuration, and its hash, name the scenes and not a path to them.
    """

    builtin: str | None = "paper-figure-2"
    offset: float = 0.1  # [m] figure 2's obstacle offset
    file: str | None = None  # a vopf-scenes/1 file, relative to the study file
    names: tuple[str, ...] = ()  # scenes of ``file`` to use; all when empty
    start: tuple[float, float] | None = None  # [m] overrides
    goal: tuple[float, float] | None = None
    every: int = 1  # train split: of each `every` consecutive scenes, the first `keep` ...
    keep: int = 1  # ... are used; the others are held out for validation
    bundled: str | None = None  # a scene set shipped with vopf ("barn"); excludes `file`


@dataclass(frozen=True)
class ObjectivesConfig:
    """An objective preset and overrides of its fields (see ObjectiveSpec)."""

    preset: str = "sec_3_2"
    window: str | None = None
    penalty: float | None = None
    scale: float | None = None
    sharp_factor: float | None = None
    inside_tolerance: float | None = None
    w1: float | None = None
    w2: float | None = None


@dataclass(frozen=True)
class SweepConfig:
    lambda_count: int = 99  # lam = 1/(n+1) .. n/(n+1): 0.01 .. 0.99
    eta_bounds: tuple[float, float] = (1.0, 6.0)
    eta_count: int = 101  # eta step 0.05 on (1, 6)


@dataclass(frozen=True)
class Case:
    """One robot of a sweep study; the margin is ``safety_margin`` or ``margin_factor * R``."""

    label: str
    robot_diameter: float  # [m]
    step_size: float  # [m]
    safety_margin: float  # [m], resolved
    eta: float = 1.0  # eta of the lambda-only sweep
    lambda_eta: bool = False  # also the lam x eta grid (section 3.3)
    paper_lambda: float | None = None  # the paper's lam* (lambda alone)
    paper_lambda_eta: tuple[float, float] | None = None  # the paper's (lam*, eta*)
    figures: tuple[str, ...] = ()  # the paper's figures this case appears in

    @property
    def robot_radius(self) -> float:
        return self.robot_diameter / 2.0


@dataclass(frozen=True)
class Variant:
    """A sensitivity variant: one unstated choice changed for one case (section 3.3)."""

    label: str
    choice: str
    case: str
    offset: float | None = None
    goal: tuple[float, float] | None = None
    window: str | None = None
    eta: float | None = None
    safety_margin: float | None = None


@dataclass(frozen=True)
class ParetoConfig:
    step_levels: int = 10  # 0.1 R .. 1.0 R
    lambda_bounds: tuple[float, float] = (0.01, 0.99)
    eta_bounds: tuple[float, float] = (0.0, 6.0)


UNICYCLE_KEYS = ("max_speed", "max_turn_rate", "max_accel", "max_turn_accel", "control_period")


def _kinematics(r: _Reader) -> Unicycle | None:
    """``[rollout] kinematics`` ("holonomic" or "unicycle") and a unicycle's limits:
    ``max_speed`` [m/s], ``max_turn_rate`` [rad/s], ``max_accel`` [m/s^2],
    ``max_turn_accel`` [rad/s^2], ``control_period`` [s] (issue 13's defaults)."""
    kind = r.string("kinematics", "holonomic", choices=("holonomic", "unicycle"))
    d = Unicycle()
    limits = [
        r.number(key, default, low=0.0)
        for key, default in zip(
            UNICYCLE_KEYS, (d.v_max, d.omega_max, d.a_max, d.alpha_max, d.dt), strict=True
        )
    ]
    if kind == "holonomic":
        given = [key for key in UNICYCLE_KEYS if r.has(key)]
        if given:
            raise r.fail(given[0], 'given only with kinematics = "unicycle" (a holonomic '
                         "robot has no such limit)", r.raw(given[0]))  # fmt: skip
        return None
    return Unicycle(*limits)


MEMORY_KEYS = ("memory_depth", "memory_gate", "memory_forget", "memory_pose_gain")
"""A ``[rollout]``'s disc-memory options (``memory = true``; vopf_runtime.memory.Memory)."""


def _memory(r: _Reader) -> Memory | None:
    """``[rollout]``'s disc memory: ``memory = true`` and the ``memory_*`` options."""
    if not r.boolean("memory", False):
        given = [key for key in MEMORY_KEYS if r.has(key)]
        if given:
            raise r.fail(given[0], "given only with `memory = true`", r.raw(given[0]))
        return None
    defaults = Memory()
    return Memory(
        depth=r.integer("memory_depth", defaults.depth, low=1),
        gate=r.number("memory_gate", defaults.gate, low=0.0),
        forget=r.integer("memory_forget", defaults.forget, low=0),
        pose_gain=r.number("memory_pose_gain", defaults.pose_gain, low=0.0, high=1.0),
    )


NOISE_KEYS = ("range_noise", "dropout", "pose_noise", "noise_seed")


@dataclass(frozen=True)
class RolloutConfig:
    """How the rollouts of a Pareto study sense and move (defaults: the paper's setting)."""

    sensor: str = "full"  # full | disc | lidar
    sensing_range: float | None = None  # [m]: disc 2, lidar 12 when not given
    lidar_beams: int = 360
    lidar_resolution_deg: float = 1.0
    escape: bool = False  # the local-minimum escape (vopf_runtime.escape)
    index: bool = False  # spatial index: the same results, faster on large scenes
    failure_tolerance: float = 0.0  # share of scenes a feasible candidate may fail on
    race: bool = False  # stop a candidate's scenes once it is infeasible for certain
    max_steps: int = 2000
    max_travel: float | None = None  # [m] travel budget: at most max_travel / step moves
    range_noise: float = 0.0  # [m] sigma of lidar ranges, or of disc centres (vopf_runtime.noise)
    dropout: float = 0.0  # probability that a beam or a sensed disc is lost at a step
    pose_noise: float = 0.0  # [m] sigma of the believed position's coordinates
    noise_seed: int = 0  # seed of the noise, in [0, 2**32)
    margin: float = 0.0  # [m] every robot's success margin unless its [[robot]] gives one
    keep: float = 0.0  # [m] every robot's kept clearance unless its [[robot]] gives one
    escape_gap: float = GAP_DEFAULT  # [m] the escape's gap beyond the grown disc
    # the robot model: None is holonomic; a unicycle's limits (issue 13); with it a
    # candidate's step column is its cruising speed, per control period
    kinematics: Unicycle | None = None
    # the disc memory (vopf_runtime.memory): None plans among each step's discs
    memory: Memory | None = None

    @property
    def noisy(self) -> bool:
        return self.range_noise > 0.0 or self.dropout > 0.0 or self.pose_noise > 0.0


@dataclass(frozen=True)
class DwaConfig:
    """``[dwa]``: the bounds NSGA-II searches the DWA's gains in
    (:mod:`vopf_study.optimize.dwa`) and the window's samples."""

    clearance_gain_bounds: tuple[float, float] = (0.0, 5.0)
    speed_gain_bounds: tuple[float, float] = (0.0, 5.0)
    horizon_bounds: tuple[float, float] = (0.5, 3.0)  # [s]
    v_samples: int = 5
    w_samples: int = 15

    @property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        return (self.clearance_gain_bounds, self.speed_gain_bounds, self.horizon_bounds)


@dataclass(frozen=True)
class TableConfig:
    """A table study writes ``table.json`` into its run directory, chosen by ``policy``.

    ``smooth``: the export's relative tolerance for smoothing the choices in the
    step size (:mod:`vopf_study.deploy.export`); 0, the default, keeps the
    policy's own choice, and so the tables (and hashes) of study files without it.
    """

    policy: str | None = None  # min-F | knee | safest; None: no table
    smooth: float = 0.0


@dataclass(frozen=True)
class NSGAConfig:
    pop_size: int = 400
    n_gen: int = 150
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    mutation_eta: float = 20.0
    crowding: str = "objectives+eta"


@dataclass(frozen=True)
class GridConfig:
    lambda_count: int = 197  # lam step 0.005 on [0.01, 0.99]
    eta_count: int = 241  # eta step 0.025 on [0, 6]


@dataclass(frozen=True)
class Robot:
    label: str
    robot_diameter: float  # [m]
    safety_margin: float  # [m], resolved
    grid: bool = True  # the exhaustive reference grid
    per_level: bool = True  # the plain per-level NSGA-II, for comparison
    margin: float = 0.0  # [m] clearance a run must keep to succeed (not eq. 5's safety_margin)
    keep: float = 0.0  # [m] clearance the controller keeps: sensed obstacles grown by it
    max_speed: float | None = None  # [m/s] a dwa study's robot: its own top speed (else rollout's)

    @property
    def robot_radius(self) -> float:
        return self.robot_diameter / 2.0


@dataclass(frozen=True)
class Figure8Config:
    robot: str
    step_factor: float = 0.7  # step = 0.7 R
    eta_values: tuple[float, ...] = (1.0, 3.0, 5.0, 7.0, 9.0)
    lambda_values: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


@dataclass(frozen=True)
class Figure9Config:
    robot: str


@dataclass(frozen=True)
class Study:
    """A parsed, resolved study file."""

    study: StudyMeta
    scene: SceneConfig = SceneConfig()
    objectives: ObjectivesConfig = ObjectivesConfig()
    sweep: SweepConfig = SweepConfig()
    cases: tuple[Case, ...] = ()
    sensitivity: tuple[Variant, ...] = ()
    pareto: ParetoConfig = ParetoConfig()
    nsga: NSGAConfig = NSGAConfig()
    grid: GridConfig = GridConfig()
    robots: tuple[Robot, ...] = ()
    figure_8: Figure8Config | None = None
    figure_9: Figure9Config | None = None
    rollout: RolloutConfig = RolloutConfig()
    table: TableConfig = TableConfig()
    dwa: DwaConfig = DwaConfig()
    source: str = field(default="", compare=False)  # the file it came from
    base_dir: str = field(default=".", compare=False)

    @property
    def kind(self) -> str:
        return self.study.kind

    @property
    def name(self) -> str:
        return self.study.name

    def to_json(self) -> dict[str, Any]:
        """The resolved configuration as plain JSON data (every default filled in)."""
        data = dataclasses.asdict(self)
        data.pop("source")
        data.pop("base_dir")
        if self.kind != "dwa":  # the field's study files keep their hashes
            data.pop("dwa")
        else:
            for key in ("pareto", "grid", "figure_8", "figure_9"):
                data.pop(key)
        if self.kind == "sweep":
            for key in (
                "pareto",
                "nsga",
                "grid",
                "robots",
                "figure_8",
                "figure_9",
                "rollout",
                "table",
            ):
                data.pop(key)
        else:
            for key in ("sweep", "cases", "sensitivity"):
                data.pop(key)
            if not self.rollout.noisy:  # study files without noise keep their hashes
                for key in NOISE_KEYS:
                    data["rollout"].pop(key)
            if not self.rollout.race:  # the configuration of every study before racing
                data["rollout"].pop("race")
            if self.rollout.kinematics is None:  # holonomic study files keep their hashes
                data["rollout"].pop("kinematics")
            if self.rollout.memory is None:  # study files without a memory keep theirs
                data["rollout"].pop("memory")
            # studies without a margin, a kept clearance or a gap of their own keep their hashes
            for key, default in (("margin", 0.0), ("keep", 0.0), ("escape_gap", GAP_DEFAULT)):
                if getattr(self.rollout, key) == default:
                    data["rollout"].pop(key)
            for robot in data["robots"]:
                for key in ("margin", "keep"):
                    if robot[key] == 0.0:
                        robot.pop(key)
                if robot["max_speed"] is None:  # pareto studies keep their hashes
                    robot.pop("max_speed")
            if self.table.smooth == 0.0:  # study files without smoothing keep their hashes
                data["table"].pop("smooth")
        if self.scene.bundled is None:
            del data["scene"]["bundled"]  # the hashes of studies without one stay as they were
        else:
            data["scene"]["bundled"] = {
                "name": self.scene.bundled,
                "sha256": bundled_sha256(self.scene.bundled),
            }
        return {"schema": SCHEMA, **data}

    def sha256(self) -> str:
        """Hash of the canonical resolved configuration (sorted keys, no whitespace)."""
        text = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --- parsing -----------------------------------------------------------------


class _Reader:
    """Typed access to one TOML table, naming ``file: key`` in every error."""

    def __init__(self, where: str, path: str, table: Any) -> None:
        self.where = where
        self.path = path
        if not isinstance(table, Mapping):
            raise StudyError(f"{where}: `{path}` must be a table; got {_show(table)}")
        self.table = dict(table)
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, expected: str, got: Any) -> StudyError:
        return StudyError(f"{self.where}: `{self.key(name)}` must be {expected}; got {_show(got)}")

    def has(self, name: str) -> bool:
        return name in self.table

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.table.get(name, default)

    def required(self, name: str) -> Any:
        if name not in self.table:
            raise StudyError(f"{self.where}: missing required key `{self.key(name)}`")
        return self.raw(name)

    def string(
        self,
        name: str,
        default: Any = None,
        *,
        choices: tuple[str, ...] = (),
        required: bool = False,
    ) -> Any:
        v = self.required(name) if required else self.raw(name, default)
        if v is None:
            return None
        if not isinstance(v, str):
            raise self.fail(name, "a string", v)
        if choices and v not in choices:
            raise self.fail(name, f"one of {list(choices)}", v)
        if required and not v:
            raise self.fail(name, "a non-empty string", v)
        return v

    def boolean(self, name: str, default: bool) -> bool:
        v = self.raw(name, default)
        if not isinstance(v, bool):
            raise self.fail(name, "true or false", v)
        return v

    def integer(self, name: str, default: Any, *, low: int = 1, required: bool = False) -> Any:
        v = self.required(name) if required else self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(name, f"an integer >= {low}", v)
        if v < low:
            raise self.fail(name, f"an integer >= {low}", v)
        return v

    def number(
        self,
        name: str,
        default: Any = None,
        *,
        low: float | None = None,
        strict: bool = True,
        high: float | None = None,
        required: bool = False,
    ) -> Any:
        v = self.required(name) if required else self.raw(name, default)
        if v is None:
            return None
        return _number_value(self, name, v, low=low, strict=strict, high=high)

    def numbers(
        self,
        name: str,
        default: Any,
        *,
        length: int | None = None,
        low: float | None = None,
        strict: bool = True,
        increasing: bool = False,
    ) -> Any:
        v = self.raw(name, default)
        if v is None:
            return None
        what = f"a list of {length} numbers" if length else "a non-empty list of numbers"
        if not isinstance(v, (list, tuple)) or (length and len(v) != length) or not v:
            raise self.fail(name, what, v)
        out = tuple(
            _number_value(self, f"{name}[{i}]", x, low=low, strict=strict) for i, x in enumerate(v)
        )
        if increasing and any(b <= a for a, b in itertools.pairwise(out)):
            raise self.fail(name, "strictly increasing", list(v))
        return out

    def strings(self, name: str, default: tuple[str, ...], choices: tuple[str, ...] = ()) -> Any:
        v = self.raw(name, list(default))
        if not isinstance(v, (list, tuple)) or not all(isinstance(s, str) for s in v):
            raise self.fail(name, "a list of strings", v)
        for s in v:
            if choices and s not in choices:
                raise self.fail(name, f"a list of strings from {list(choices)}", v)
        return tuple(v)

    def done(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise StudyError(
                f"{self.where}: unknown key `{self.key(unknown[0])}`; "
                f"expected one of {sorted(self.used)}"
            )


def _number_value(
    r: _Reader,
    name: str,
    v: Any,
    *,
    low: float | None = None,
    strict: bool = True,
    high: float | None = None,
) -> float:
    bound = ""
    if low is not None:
        bound = f" {'>' if strict else '>='} {low:g}"
    if high is not None:
        bound += f"{' and' if bound else ''} <= {high:g}"
    expected = f"a finite number{bound}"
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise r.fail(name, expected, v)
    x = float(v)
    if low is not None and (x <= low if strict else x < low):
        raise r.fail(name, expected, v)
    if high is not None and x > high:
        raise r.fail(name, expected, v)
    return x


def _show(v: Any) -> str:
    if isinstance(v, Mapping):
        return "a table"
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _margin(r: _Reader, radius: float) -> float:
    has_m, has_f = r.has("safety_margin"), r.has("margin_factor")
    if has_m and has_f:
        raise StudyError(
            f"{r.where}: `{r.key('safety_margin')}` and `{r.key('margin_factor')}` "
            "exclude each other; give one"
        )
    if has_m:
        return r.number("safety_margin", low=0.0, strict=False)
    return round(r.number("margin_factor", 1.0, low=0.0, strict=False) * radius, 12)


def _tables(where: str, data: Mapping[str, Any], name: str) -> list[_Reader]:
    v = data.get(name, [])
    if not isinstance(v, list) or not all(isinstance(t, Mapping) for t in v):
        raise StudyError(f"{where}: `{name}` must be an array of tables [[{name}]]; got {_show(v)}")
    return [_Reader(where, f"{name}[{i}]", t) for i, t in enumerate(v)]


def _label(r: _Reader, seen: set[str]) -> str:
    label = r.string("label", required=True)
    if not _LABEL.fullmatch(label):
        raise r.fail("label", "letters, digits, '.', '_' or '-' (it names files)", label)
    if label in seen:
        raise r.fail("label", "unique", label)
    seen.add(label)
    return label


def parse_study(data: Mapping[str, Any], *, where: str = "study", base_dir: str = ".") -> Study:
    """A :class:`Study` from the TOML mapping ``data``; ``where`` names it in errors."""
    top = _Reader(where, "", data)
    if not top.has("study"):
        raise StudyError(f"{where}: missing required table `[study]`")

    r = _Reader(where, "study", top.raw("study"))
    kind = r.string("kind", choices=KINDS, required=True)
    meta = StudyMeta(
        name=r.string("name", required=True),
        kind=kind,
        title=r.string("title", ""),
        section=r.string("section", ""),
        seed=r.integer("seed", 1, low=0),
    )
    r.done()

    r = _Reader(where, "scene", top.raw("scene", {}))
    sources = [k for k in ("builtin", "file", "bundled") if r.has(k)]
    scene = SceneConfig(
        builtin=r.string("builtin", None if sources else "paper-figure-2", choices=BUILTIN_SCENES),
        offset=r.number("offset", 0.1, low=0.0, strict=False),
        file=r.string("file"),
        names=r.strings("names", ()),
        start=r.numbers("start", None, length=2),
        goal=r.numbers("goal", None, length=2),
        every=r.integer("every", 1),
        keep=r.integer("keep", 1),
        bundled=r.string("bundled", choices=bundled_names()),
    )
    if scene.keep > scene.every:
        raise r.fail("keep", f"an integer from 1 to `scene.every` ({scene.every})", scene.keep)
    if len(sources) > 1:
        raise StudyError(
            f"{where}: `scene.{sources[0]}` and `scene.{sources[1]}` exclude each other; give one"
        )
    if scene.file is not None:
        path = Path(scene.file)
        name = bundled_name_of(path if path.is_absolute() else Path(base_dir) / path)
        if name is not None:  # the bundled set by its path (or a copy of it): the same scenes
            scene = dataclasses.replace(scene, file=None, bundled=name)
    r.done()

    r = _Reader(where, "objectives", top.raw("objectives", {}))
    objectives = ObjectivesConfig(
        preset=r.string("preset", "sec_3_4" if kind == "pareto" else "sec_3_2", choices=PRESETS),
        window=r.string("window", choices=WINDOWS),
        penalty=r.number("penalty", low=0.0, strict=False),
        scale=r.number("scale", low=0.0),
        sharp_factor=r.number("sharp_factor", low=0.0, strict=False),
        inside_tolerance=r.number("inside_tolerance", low=0.0, strict=False),
        w1=r.number("w1", low=0.0, strict=False),
        w2=r.number("w2", low=0.0, strict=False),
    )
    r.done()

    common = {"study": meta, "scene": scene, "objectives": objectives}
    if kind == "sweep":
        study = Study(**common, **_parse_sweep(where, top, data))
    elif kind == "dwa":
        study = Study(**common, **_parse_dwa(where, top, data))
    else:
        study = Study(**common, **_parse_pareto(where, top, data))
    top.done()
    return dataclasses.replace(study, source=where, base_dir=base_dir)


def _parse_sweep(where: str, top: _Reader, data: Mapping[str, Any]) -> dict[str, Any]:
    r = _Reader(where, "sweep", top.raw("sweep", {}))
    sweep = SweepConfig(
        lambda_count=r.integer("lambda_count", 99),
        eta_bounds=r.numbers(
            "eta_bounds", (1.0, 6.0), length=2, low=0.0, strict=False, increasing=True
        ),
        eta_count=r.integer("eta_count", 101),
    )
    r.done()
    top.raw("case")
    cases = []
    seen: set[str] = set()
    for r in _tables(where, data, "case"):
        label = _label(r, seen)
        diameter = r.number("robot_diameter", low=0.0, required=True)
        pl = r.numbers("paper_lambda_eta", None, length=2, low=0.0)
        cases.append(
            Case(
                label=label,
                robot_diameter=diameter,
                step_size=r.number("step_size", low=0.0, required=True),
                safety_margin=_margin(r, diameter / 2.0),
                eta=r.number("eta", 1.0, low=0.0),
                lambda_eta=r.boolean("lambda_eta", False),
                paper_lambda=r.number("paper_lambda", low=0.0),
                paper_lambda_eta=pl,
                figures=r.strings("figures", (), FIGURES),
            )
        )
        r.done()
    if not cases:
        raise StudyError(f"{where}: a sweep study needs at least one [[case]]; got none")
    top.raw("sensitivity")
    variants = []
    seen = set()
    labels = {c.label for c in cases}
    for r in _tables(where, data, "sensitivity"):
        v = Variant(
            label=_label(r, seen),
            choice=r.string("choice", choices=CHOICES, required=True),
            case=r.string("case", required=True),
            offset=r.number("offset", low=0.0, strict=False),
            goal=r.numbers("goal", None, length=2),
            window=r.string("window", choices=WINDOWS),
            eta=r.number("eta", low=0.0),
            safety_margin=r.number("safety_margin", low=0.0, strict=False),
        )
        if v.case not in labels:
            raise r.fail("case", f"the label of a [[case]] ({sorted(labels)})", v.case)
        r.done()
        variants.append(v)
    return {"sweep": sweep, "cases": tuple(cases), "sensitivity": tuple(variants)}


def _parse_dwa(where: str, top: _Reader, data: Mapping[str, Any]) -> dict[str, Any]:
    """A dwa study: a pareto study's ``[nsga]``, ``[rollout]``, ``[table]`` and
    ``[[robot]]``, with ``[dwa]`` in place of ``[pareto]`` and ``[grid]``."""
    for name in ("pareto", "grid", "figure_8", "figure_9"):
        if top.has(name):
            raise StudyError(
                f"{where}: `[{name}]` is for pareto studies; a dwa study tunes the DWA's gains "
                f"(`[dwa]`), found `[{name}]`"
            )
    r = _Reader(where, "dwa", top.raw("dwa", {}))
    d = DwaConfig()
    dwa = DwaConfig(
        clearance_gain_bounds=r.numbers("clearance_gain_bounds", d.clearance_gain_bounds,
                                        length=2, low=0.0, strict=False, increasing=True),
        speed_gain_bounds=r.numbers("speed_gain_bounds", d.speed_gain_bounds, length=2,
                                    low=0.0, strict=False, increasing=True),
        horizon_bounds=r.numbers("horizon_bounds", d.horizon_bounds, length=2, low=0.0,
                                 increasing=True),
        v_samples=r.integer("v_samples", d.v_samples),
        w_samples=r.integer("w_samples", d.w_samples),
    )  # fmt: skip
    r.done()
    parsed = _parse_pareto(where, top, data, dwa=True)
    if parsed["table"].policy == "knee":
        raise StudyError(
            f'{where}: `table.policy` of a dwa study must be "min-F" or "safest"; found "knee"'
        )
    if parsed["rollout"].kinematics is None:
        raise StudyError(
            f'{where}: `rollout.kinematics` must be "unicycle" in a dwa study (the DWA '
            f'drives a differential-drive robot); found "holonomic"'
        )
    return {**parsed, "dwa": dwa}


def _parse_pareto(
    where: str, top: _Reader, data: Mapping[str, Any], *, dwa: bool = False
) -> dict[str, Any]:
    r = _Reader(where, "pareto", top.raw("pareto", {}))
    lb = r.numbers("lambda_bounds", (0.01, 0.99), length=2, low=0.0, increasing=True)
    if lb[1] > 1.0:
        raise r.fail("lambda_bounds", "inside (0, 1]", list(lb))
    pareto = ParetoConfig(
        step_levels=r.integer("step_levels", 10),
        lambda_bounds=lb,
        eta_bounds=r.numbers(
            "eta_bounds", (0.0, 6.0), length=2, low=0.0, strict=False, increasing=True
        ),
    )
    r.done()
    r = _Reader(where, "nsga", top.raw("nsga", {}))
    nsga = NSGAConfig(
        pop_size=r.integer("pop_size", 400, low=4),
        n_gen=r.integer("n_gen", 150, low=1),
        crossover_prob=r.number("crossover_prob", 0.9, low=0.0, strict=False, high=1.0),
        crossover_eta=r.number("crossover_eta", 15.0, low=0.0),
        mutation_eta=r.number("mutation_eta", 20.0, low=0.0),
        crowding=r.string("crowding", "objectives+eta", choices=CROWDINGS),
    )
    r.done()
    if nsga.pop_size < pareto.step_levels and not dwa:
        raise StudyError(
            f"{where}: `nsga.pop_size` must be at least `pareto.step_levels` "
            f"({pareto.step_levels}); got {nsga.pop_size}"
        )
    r = _Reader(where, "grid", top.raw("grid", {}))
    grid = GridConfig(
        lambda_count=r.integer("lambda_count", 197), eta_count=r.integer("eta_count", 241)
    )
    r.done()
    top.raw("robot")
    robots = []
    own: list[tuple[float | None, float | None]] = []  # each robot's margin and keep, if given
    seen: set[str] = set()
    for r in _tables(where, data, "robot"):
        label = _label(r, seen)
        diameter = r.number("robot_diameter", low=0.0, required=True)
        robots.append(
            Robot(
                label=label,
                robot_diameter=diameter,
                safety_margin=_margin(r, diameter / 2.0),
                grid=r.boolean("grid", not dwa),
                per_level=r.boolean("per_level", not dwa),
                max_speed=r.number("max_speed", low=0.0) if dwa else None,
            )
        )
        own.append(
            (r.number("margin", low=0.0, strict=False), r.number("keep", low=0.0, strict=False))
        )
        r.done()
    if not robots:
        raise StudyError(f"{where}: a pareto study needs at least one [[robot]]; got none")
    labels = {b.label for b in robots}
    figure_8 = figure_9 = None
    if top.has("figure_8"):
        r = _Reader(where, "figure_8", top.raw("figure_8"))
        figure_8 = Figure8Config(
            robot=r.string("robot", required=True),
            step_factor=r.number("step_factor", 0.7, low=0.0),
            eta_values=r.numbers("eta_values", (1.0, 3.0, 5.0, 7.0, 9.0), low=0.0, strict=False),
            lambda_values=r.numbers("lambda_values", tuple(k / 10 for k in range(1, 10)), low=0.0),
        )
        if figure_8.robot not in labels:
            raise r.fail("robot", f"the label of a [[robot]] ({sorted(labels)})", figure_8.robot)
        r.done()
    if top.has("figure_9"):
        r = _Reader(where, "figure_9", top.raw("figure_9"))
        figure_9 = Figure9Config(robot=r.string("robot", required=True))
        if figure_9.robot not in labels:
            raise r.fail("robot", f"the label of a [[robot]] ({sorted(labels)})", figure_9.robot)
        r.done()
    r = _Reader(where, "rollout", top.raw("rollout", {}))
    rollout = RolloutConfig(
        sensor=r.string("sensor", "full", choices=("full", "disc", "lidar")),
        sensing_range=r.number("sensing_range", low=0.0),
        lidar_beams=r.integer("lidar_beams", 360),
        lidar_resolution_deg=r.number("lidar_resolution_deg", 1.0, low=0.0, high=360.0),
        escape=r.boolean("escape", False),
        index=r.boolean("index", False),
        failure_tolerance=r.number("failure_tolerance", 0.0, low=0.0, strict=False, high=1.0),
        race=r.boolean("race", False),
        max_steps=r.integer("max_steps", 2000),
        max_travel=r.number("max_travel", low=0.0),
        range_noise=r.number("range_noise", 0.0, low=0.0, strict=False),
        dropout=r.number("dropout", 0.0, low=0.0, strict=False, high=1.0),
        pose_noise=r.number("pose_noise", 0.0, low=0.0, strict=False),
        noise_seed=r.integer("noise_seed", 0, low=0),
        margin=r.number("margin", 0.0, low=0.0, strict=False),
        keep=r.number("keep", 0.0, low=0.0, strict=False),
        escape_gap=r.number("escape_gap", GAP_DEFAULT, low=0.0),
        kinematics=_kinematics(r),
        memory=_memory(r),
    )
    robots = [
        dataclasses.replace(
            robot,
            margin=rollout.margin if m is None else m,
            keep=rollout.keep if k is None else k,
        )
        for robot, (m, k) in zip(robots, own, strict=True)
    ]
    if rollout.dropout >= 1.0:
        raise r.fail("dropout", "a probability in [0, 1)", rollout.dropout)
    if not 0 <= rollout.noise_seed < 2**32:
        raise r.fail("noise_seed", "an integer in [0, 2**32)", rollout.noise_seed)
    if rollout.memory is not None and rollout.sensor != "disc":
        raise r.fail("sensor", '"disc" with `memory = true` (the memory remembers sensed '
                     "discs)", rollout.sensor)  # fmt: skip
    if rollout.noisy and rollout.sensor == "full":
        raise r.fail("sensor", "disc or lidar sensing with noise (full knowledge senses nothing)",
                     rollout.sensor)  # fmt: skip
    r.done()
    r = _Reader(where, "table", top.raw("table", {}))
    table = TableConfig(
        policy=r.string("policy", None, choices=("min-F", "knee", "safest")),
        smooth=r.number("smooth", 0.0, low=0.0, strict=False),
    )
    r.done()
    return {
        "pareto": pareto,
        "nsga": nsga,
        "grid": grid,
        "robots": tuple(robots),
        "figure_8": figure_8,
        "figure_9": figure_9,
        "rollout": rollout,
        "table": table,
    }


def load_study(path: str | os.PathLike[str]) -> Study:
    """Read and parse a study file; raises :class:`StudyError` naming the file and key."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise StudyError(f"{p}: cannot read study file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise StudyError(f"{p}: study file is not UTF-8 text: {exc.reason}") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{p}: invalid TOML: {exc}") from None
    return parse_study(data, where=str(p), base_dir=str(p.parent))
