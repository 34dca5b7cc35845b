"""Export Pareto sets as a parameter table (the format of :mod:`vopf_runtime.table`).

:func:`export_table` is pure: plain Pareto-set data in, a sealed table
document (a dict) out. :func:`write_table` validates a document and writes it
atomically. The policies that pick one point per step level from its Pareto
set (:data:`POLICIES`, documented in docs/runtime.md):

``min-F``
    least F = w1 * alphapath + w2 * d with w1 = w2 = 1 (the paper's eq. 8).
``knee``
    the point farthest from the straight line through the two extreme points
    of the front (least d, least alphapath), toward the ideal point, after
    normalising each objective to [0, 1] over the front (Das 1999; Deb & Gupta
    2011's "knee" by distance to the extreme line). Fronts of fewer than three
    points, or with no point strictly on the ideal side of that line, fall back
    to the least normalised sum.
``safest``
    least d (closest to the safety margin along the path); ties by least alphapath.

Ties left after these rules are broken by (d, alphapath, lambda, eta), so the
choice is deterministic.

**Smoothing in the step size** (``smooth``, default :data:`SMOOTH_DEFAULT`).
Where the objectives hardly tell candidates apart, the policy's choices of
neighbouring step levels may jump across the parameter space. With
``smooth = tol > 0`` each level's *candidates* are the policy's choice and
every point of the level's input set (dominated ones included) within ``tol``
of it on the policy's own criterion:

``min-F``
    F <= (1 + tol) * F of the choice;
``safest``
    d <= (1 + tol) * d of the choice;
``knee``
    normalised sum u + v <= that of the knee + tol (u, v: d and alphapath
    normalised to [0, 1] over the front, so tol is a fraction of the front's
    ranges); where the knee falls back to min-F (fewer than three points, a
    degenerate range), min-F's rule.

Among them an exact dynamic programme over the step levels of each robot
(Viterbi: order-independent and optimal) picks one point per level so that the
total jump between neighbouring levels is least, the jump being
``|dx| + |dy|`` with x = lambda and y = ln(eta) each normalised to [0, 1] over
the range of the points the robot entry keeps (all its levels); so it minimises
the sum of the normalised total variations of lambda and log-eta. Ties go to
the chain with fewer levels away from the policy's own choice, then to
candidates in the order (the choice, then by (d, alphapath, lambda, eta)).
``smooth = 0`` gives the policy's choice at every level, bit for bit the table
of an export without smoothing (no ``smoothing`` record).

A level's ``undetermined`` lists ``"lambda"`` (``"eta"``) when its candidates
span more than ``undetermined_span`` (default :data:`UNDETERMINED_SPAN`) of
that normalised range. Each level's ``pareto`` list keeps the non-dominated
set and, with smoothing, the dominated candidates too (the chosen point must be
one of them); the table's top-level ``smoothing`` records both numbers.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from vopf_runtime import __version__, dump_table, load_table
from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.codec import ROBOT_OPTIONAL, seal_table
from vopf_runtime.table import schema_version_for
from vopf_study.studies.formats import PARETO_FORMAT

__all__ = [
    "POLICIES",
    "SMOOTH_DEFAULT",
    "UNDETERMINED_SPAN",
    "choose",
    "export_table",
    "group_by_step",
    "non_dominated",
    "smooth_levels",
    "within_tolerance",
    "write_table",
]

Point = Mapping[str, float]
POLICIES = ("min-F", "knee", "safest")
_KEYS = ("lambda", "eta", "d", "alphapath")
SMOOTH_DEFAULT = 0.05
"""Default relative tolerance of the smoothing in the step size (see the module docstring)."""
UNDETERMINED_SPAN = 0.25
"""Default fraction of a parameter's range its candidates must span to be undetermined."""


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"export_table(): `{where}` must be a finite number; got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"export_table(): `{where}` must be a finite number; got {value!r}"
        ) from None
    if not math.isfinite(x):
        raise ValueError(f"export_table(): `{where}` must be a finite number; got {x!r}")
    return x


def _points(where: str, raw: Any) -> list[dict[str, float]]:
    if isinstance(raw, (str, bytes, Mapping)) or not isinstance(raw, Sequence):
        raise ValueError(f"export_table(): `{where}` must be a list of points; got {raw!r:.60}")
    out = []
    for i, p in enumerate(raw):
        if not isinstance(p, Mapping):
            raise ValueError(
                f"export_table(): `{where}[{i}]` must be a mapping with {', '.join(_KEYS)}; "
                f"got {p!r:.60}"
            )
        missing = [k for k in _KEYS if k not in p]
        if missing:
            raise ValueError(f"export_table(): `{where}[{i}]` lacks {', '.join(missing)}")
        out.append({k: _number(f"{where}[{i}].{k}", p[k]) for k in _KEYS})
    return out


def _sort_key(p: Point) -> tuple[float, float, float, float]:
    return (p["d"], p["alphapath"], p["lambda"], p["eta"])


def non_dominated(points: Sequence[Point]) -> list[dict[str, float]]:
    """The points no other point dominates in (d, alphapath), without duplicates, sorted.

    Sorted by (d, alphapath, lambda, eta). A point dominates another if it is no
    worse in both objectives and better in one.
    """
    ordered = sorted((dict(p) for p in points), key=_sort_key)
    front: list[dict[str, float]] = []
    best_alpha = math.inf
    last: tuple[float, float] | None = None
    for p in ordered:
        objectives = (p["d"], p["alphapath"])
        if last is not None and objectives == last:
            # the same objectives as the previous kept point: not dominated, keep it
            # unless it is an exact duplicate
            if front and all(front[-1][k] == p[k] for k in _KEYS):
                continue
            front.append(p)
            continue
        if p["alphapath"] < best_alpha:
            front.append(p)
            best_alpha = p["alphapath"]
            last = objectives
    return front


def _min_f(front: Sequence[Point]) -> int:
    return min(range(len(front)), key=lambda i: (front[i]["alphapath"] + front[i]["d"], i))


def _safest(front: Sequence[Point]) -> int:
    return min(range(len(front)), key=lambda i: (front[i]["d"], front[i]["alphapath"], i))


def _knee(front: Sequence[Point]) -> int:
    d = [p["d"] for p in front]
    a = [p["alphapath"] for p in front]
    d_lo, d_hi, a_lo, a_hi = min(d), max(d), min(a), max(a)
    if len(front) < 3 or d_hi <= d_lo or a_hi <= a_lo:
        return _min_f(front)
    u = [(x - d_lo) / (d_hi - d_lo) for x in d]
    v = [(y - a_lo) / (a_hi - a_lo) for y in a]
    ia = _safest(front)  # extreme of least d: normalised (0, 1) on a proper front
    ib = min(range(len(front)), key=lambda i: (a[i], d[i], i))  # least alphapath: (1, 0)
    ax, ay, bx, by = u[ia], v[ia], u[ib], v[ib]
    length = math.hypot(bx - ax, by - ay)
    if length == 0.0:
        return _min_f(front)
    # signed distance toward the ideal point (0, 0): positive below the line A-B
    sign = 1.0 if ((bx - ax) * (0.0 - ay) - (by - ay) * (0.0 - ax)) > 0 else -1.0
    best, best_dist = -1, 0.0
    for i in range(len(front)):
        dist = sign * ((bx - ax) * (v[i] - ay) - (by - ay) * (u[i] - ax)) / length
        if dist > best_dist + 1e-12:
            best, best_dist = i, dist
    if best < 0:
        return min(range(len(front)), key=lambda i: (u[i] + v[i], i))
    return best


_POLICY_FN: dict[str, Callable[[Sequence[Point]], int]] = {
    "min-F": _min_f,
    "knee": _knee,
    "safest": _safest,
}


def choose(front: Sequence[Point], policy: str) -> int:
    """Index into ``front`` of the point ``policy`` picks (see the module docstring)."""
    if policy not in _POLICY_FN:
        raise ValueError(f"choose(): `policy` must be one of {', '.join(POLICIES)}; got {policy!r}")
    if not front:
        raise ValueError("choose(): `front` must hold at least one point; got none")
    return _POLICY_FN[policy](front)


def _knee_is_min_f(front: Sequence[Point]) -> bool:
    """True where :func:`_knee` falls back to :func:`_min_f` (its first two tests)."""
    d = [p["d"] for p in front]
    a = [p["alphapath"] for p in front]
    if len(front) < 3 or max(d) <= min(d) or max(a) <= min(a):
        return True
    ia = _safest(front)
    ib = min(range(len(front)), key=lambda i: (a[i], d[i], i))
    return (front[ia]["d"], front[ia]["alphapath"]) == (front[ib]["d"], front[ib]["alphapath"])


def within_tolerance(
    front: Sequence[Point], points: Sequence[Point], policy: str, tol: float
) -> list[dict[str, float]]:
    """One level's candidates: the policy's choice on ``front``, then ``points`` within ``tol``.

    ``front`` is the level's non-dominated set (:func:`non_dominated`), ``points``
    any points of the level (dominated ones too); the rule per policy is in the
    module docstring. The choice comes first, the others follow once each, sorted
    by (d, alphapath, lambda, eta). ``tol = 0`` gives the choice alone.
    """
    best = dict(front[choose(front, policy)])
    out = [best]
    if tol <= 0.0:
        return out
    if policy == "safest":
        bound = (1.0 + tol) * best["d"]
        ok: Callable[[Point], bool] = lambda p: p["d"] <= bound  # noqa: E731
    elif policy == "knee" and not _knee_is_min_f(front):
        d_lo = min(p["d"] for p in front)
        d_rng = max(p["d"] for p in front) - d_lo
        a_lo = min(p["alphapath"] for p in front)
        a_rng = max(p["alphapath"] for p in front) - a_lo

        def nsum(p: Point) -> float:
            return (p["d"] - d_lo) / d_rng + (p["alphapath"] - a_lo) / a_rng

        bound = nsum(best) + tol
        ok = lambda p: nsum(p) <= bound  # noqa: E731
    else:  # min-F, and the knee where it is min-F
        bound = (1.0 + tol) * (best["alphapath"] + best["d"])
        ok = lambda p: p["alphapath"] + p["d"] <= bound  # noqa: E731
    seen = {tuple(best[k] for k in _KEYS)}
    for p in sorted(points, key=_sort_key):
        key = tuple(p[k] for k in _KEYS)
        if key not in seen and ok(p):
            seen.add(key)
            out.append(dict(p))
    return out


def _scale(values: Sequence[float]) -> Callable[[float], float]:
    lo, hi = min(values), max(values)
    if not hi > lo:
        return lambda x: 0.0
    return lambda x: (x - lo) / (hi - lo)


def smooth_levels(
    candidates: Sequence[Sequence[Point]], span: float = UNDETERMINED_SPAN
) -> tuple[list[int], list[tuple[str, ...]]]:
    """The chain of least total jump through one robot's levels, and what each left open.

    ``candidates[j]``: level j's candidates (step sizes increasing), the policy's
    choice first (:func:`within_tolerance`). Returns the index picked per level
    (exact dynamic programme; jump and ties as in the module docstring) and per
    level the names among ("lambda", "eta") whose candidates span more than
    ``span`` of their normalised range (x, y over every candidate of the robot).
    """
    flat = [p for level in candidates for p in level]
    sx = _scale([p["lambda"] for p in flat])
    sy = _scale([math.log(p["eta"]) for p in flat])
    xy = [[(sx(p["lambda"]), sy(math.log(p["eta"]))) for p in level] for level in candidates]
    undetermined = []
    for level in xy:
        names = []
        for axis, name in ((0, "lambda"), (1, "eta")):
            vals = [c[axis] for c in level]
            if max(vals) - min(vals) > span:
                names.append(name)
        undetermined.append(tuple(names))
    if not xy:
        return [], []
    # cost[k] = (total jump, levels not at the policy's choice) of the best chain ending in k
    cost = [(0.0, int(k != 0)) for k in range(len(xy[0]))]
    back: list[list[int]] = []
    for j in range(1, len(xy)):
        new_cost, links = [], []
        for k, (x, y) in enumerate(xy[j]):
            best_i, best_c = -1, (math.inf, 0)
            for i, (px, py) in enumerate(xy[j - 1]):
                c = (cost[i][0] + abs(x - px) + abs(y - py), cost[i][1] + int(k != 0))
                if c < best_c:
                    best_i, best_c = i, c
            new_cost.append(best_c)
            links.append(best_i)
        cost = new_cost
        back.append(links)
    k = min(range(len(cost)), key=lambda i: (cost[i], i))
    picks = [k]
    for links in reversed(back):
        k = links[k]
        picks.append(k)
    picks.reverse()
    return picks, undetermined


def group_by_step(points: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per-step Pareto sets from points that carry their ``step_size``.

    NSGA-II over (lambda, eta, step) (the paper's section 3.4) yields one front
    whose members have different step sizes; a table wants, per step size, the
    points non-dominated *at that step size*. Each point is a mapping with
    ``step_size``, ``lambda``, ``eta``, ``d``, ``alphapath``; the result is the
    ``steps`` list of one robot for :func:`export_table`, step sizes increasing.
    """
    by_step: dict[float, list[dict[str, float]]] = {}
    for i, p in enumerate(points):
        if not isinstance(p, Mapping) or "step_size" not in p:
            raise ValueError(f"group_by_step(): `points[{i}]` must be a mapping with step_size")
        step = _number(f"points[{i}].step_size", p["step_size"])
        by_step.setdefault(step, []).extend(_points(f"points[{i}]", [p]))
    return [{"step_size": s, "pareto": non_dominated(by_step[s])} for s in sorted(by_step)]


def _generator(info: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(info, Mapping):
        raise ValueError(f"export_table(): `generator_info` must be a mapping; got {info!r:.60}")
    known = {"package", "version", "config_sha256", "seed", "description"}
    unknown = sorted(set(info) - known)
    if unknown:
        raise ValueError(
            f"export_table(): `generator_info` has unknown key {unknown[0]!r}; "
            f"expected some of {sorted(known)}"
        )
    if "config_sha256" not in info:
        raise ValueError(
            "export_table(): `generator_info` lacks `config_sha256` (sha256 of the study file)"
        )
    return {
        "package": info.get("package", "vopf"),
        "version": info.get("version", __version__),
        "config_sha256": info["config_sha256"],
        "seed": info.get("seed"),
        "description": info.get("description", ""),
    }


def export_table(
    pareto_sets: Sequence[Mapping[str, Any]],
    policy: str,
    generator_info: Mapping[str, Any],
    *,
    created: str | None = None,
    smooth: float = SMOOTH_DEFAULT,
    undetermined_span: float = UNDETERMINED_SPAN,
) -> dict[str, Any]:
    """Build a sealed table document from Pareto sets; pure (no I/O).

    ``pareto_sets``: one mapping per robot, ``{"robot_diameter": D, "safety_margin": M,
    "steps": [{"step_size": S, "pareto": [{"lambda", "eta", "d", "alphapath"}, ...]},
    ...], "escape"?: {...}, "margin"?, "keep"?, "noise"?, "kinematics"?}`` [m]; robots and
    step levels in any order (they are sorted); the optional fields
    (:data:`vopf_runtime.codec.ROBOT_OPTIONAL`) are carried into the robot's entry as
    they are. Only the
    non-dominated points of each set are kept (:func:`non_dominated`); ``policy``
    (:data:`POLICIES`) picks the chosen one. ``generator_info``: ``config_sha256``
    (required), ``seed``, ``description``, ``package``, ``version`` (default: this
    package). ``created`` (ISO 8601 with time zone) defaults to now, UTC.
    ``smooth`` (relative tolerance >= 0) and ``undetermined_span`` (a fraction in
    (0, 1]) smooth the choices in the step size (module docstring); ``smooth=0``
    gives each level the policy's own choice.

    Returns the document with its ``content_sha256``; :func:`vopf_runtime.load_table`
    accepts it. Raises ``ValueError`` for bad data (an empty Pareto set included)
    and :class:`vopf_runtime.TableError` for a table the format refuses.
    """
    if policy not in POLICIES:
        raise ValueError(
            f"export_table(): `policy` must be one of {', '.join(POLICIES)}; got {policy!r}"
        )
    tol = _number("smooth", smooth)
    if tol < 0.0:
        raise ValueError(f"export_table(): `smooth` must be a finite number >= 0; got {tol!r}")
    span = _number("undetermined_span", undetermined_span)
    if not 0.0 < span <= 1.0:
        raise ValueError(f"export_table(): `undetermined_span` must be in (0, 1]; got {span!r}")
    if isinstance(pareto_sets, (str, bytes, Mapping)) or not isinstance(pareto_sets, Sequence):
        raise ValueError(
            f"export_table(): `pareto_sets` must be a list of robots; got {pareto_sets!r:.60}"
        )
    robots: list[dict[str, Any]] = []
    for ri, robot in enumerate(pareto_sets):
        where = f"pareto_sets[{ri}]"
        if not isinstance(robot, Mapping):
            raise ValueError(f"export_table(): `{where}` must be a mapping; got {robot!r:.60}")
        for key in ("robot_diameter", "safety_margin", "steps"):
            if key not in robot:
                raise ValueError(f"export_table(): `{where}` lacks `{key}`")
        raw_steps = robot["steps"]
        if isinstance(raw_steps, (str, bytes, Mapping)) or not isinstance(raw_steps, Sequence):
            raise ValueError(f"export_table(): `{where}.steps` must be a list of step levels")
        steps: list[dict[str, Any]] = []
        for si, level in enumerate(raw_steps):
            w = f"{where}.steps[{si}]"
            if not isinstance(level, Mapping) or "step_size" not in level or "pareto" not in level:
                raise ValueError(f"export_table(): `{w}` must be a mapping with step_size, pareto")
            points = _points(f"{w}.pareto", level["pareto"])
            front = non_dominated(points)
            if not front:
                raise ValueError(
                    f"export_table(): `{w}.pareto` is empty: no candidate to choose from at "
                    f"step size {level['step_size']!r}"
                )
            candidates = within_tolerance(front, points, policy, tol)
            steps.append(
                {
                    "step_size": _number(f"{w}.step_size", level["step_size"]),
                    "candidates": candidates,
                    "pareto": front,
                }
            )
        steps.sort(key=lambda s: s["step_size"])
        picks, undetermined = smooth_levels([s["candidates"] for s in steps], span)
        for level, k, names in zip(steps, picks, undetermined, strict=True):
            candidates = level.pop("candidates")
            front = level.pop("pareto")
            extra = [p for p in candidates[1:] if p not in front]  # dominated candidates
            level.update(candidates[k])
            if names:
                level["undetermined"] = list(names)
            level["pareto"] = sorted(front + extra, key=_sort_key) if extra else front
        entry: dict[str, Any] = {
            "robot_diameter": _number(f"{where}.robot_diameter", robot["robot_diameter"]),
            "safety_margin": _number(f"{where}.safety_margin", robot["safety_margin"]),
            "steps": steps,
        }
        for key in ROBOT_OPTIONAL:  # carried as they are; validated by seal_table
            if robot.get(key) is not None:
                value = robot[key]
                entry[key] = dict(value) if isinstance(value, Mapping) else value
        robots.append(entry)
    robots.sort(key=lambda r: r["robot_diameter"])
    if created is None:
        created = datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    doc: dict[str, Any] = {
        "schema_version": schema_version_for(robots),
        "generator": _generator(generator_info),
        "created": created,
        "policy": policy,
        "robots": robots,
    }
    if tol > 0.0:
        doc["smoothing"] = {"tolerance": tol, "undetermined_span": span}
    return seal_table(doc)  # validates; normalised, in schema order, hash computed


def write_table(path: str | os.PathLike[str], table_dict: Mapping[str, Any]) -> Path:
    """Validate ``table_dict`` and write it to ``path`` atomically (temp file, fsync, rename).

    Written with ``allow_nan=False`` by :func:`vopf_runtime.dump_table`; raises
    :class:`vopf_runtime.TableError` for an invalid table (nothing is written),
    ``OSError`` when the file cannot be written (no partial file is left).
    """
    return atomic_write_text(path, dump_table(load_table(table_dict)))


# --- run directories: pareto.json -------------------------------------------


def read_pareto(run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``pareto.json`` and ``run.json`` of a completed run; ValueError naming what is wrong."""
    if not run_dir.is_dir():
        raise ValueError(f"{run_dir}: not a run directory (no such folder)")
    if not (run_dir / "complete").exists():
        raise ValueError(f"{run_dir}: the run did not complete (no `complete` marker)")
    pareto_path = run_dir / "pareto.json"
    if not pareto_path.exists():
        raise ValueError(f"{run_dir}: holds no pareto.json; only Pareto studies can be exported")
    docs = []
    for path in (pareto_path, run_dir / "run.json"):
        try:
            docs.append(json.loads(path.read_text(encoding="utf-8")))
        except OSError as exc:
            raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    pareto, meta = docs
    if not isinstance(pareto, Mapping) or pareto.get("format") != PARETO_FORMAT:
        found = pareto.get("format") if isinstance(pareto, Mapping) else type(pareto).__name__
        raise ValueError(f"{pareto_path}: `format` must be {PARETO_FORMAT!r}; got {found!r}")
    return dict(pareto), dict(meta)


def pareto_sets_of(pareto: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The robots of a ``vopf-pareto/1`` document in :func:`export_table`'s form."""
    out = []
    for robot in pareto.get("robots", []):
        entry: dict[str, Any] = {
            "robot_diameter": robot["robot_diameter"],
            "safety_margin": robot["safety_margin"],
            "steps": [
                {
                    "step_size": level["step_size"],
                    "pareto": [
                        {k: p[k] for k in ("lambda", "eta", "d", "alphapath")}
                        for p in level["points"]
                    ],
                }
                for level in robot["steps"]
            ],
        }
        for key in ROBOT_OPTIONAL:
            if robot.get(key) is not None:
                entry[key] = robot[key]
        out.append(entry)
    return out


def table_from_run(run_dir: Path, policy: str, *, smooth: float = SMOOTH_DEFAULT) -> dict[str, Any]:
    """The table of a completed run's ``pareto.json`` (``vopf export``)."""
    pareto, meta = read_pareto(run_dir)
    info = {
        "config_sha256": meta.get("config_sha256", ""),
        "seed": meta.get("seed"),
        "description": f"vopf export {run_dir.name} --policy {policy} --smooth {smooth:g}: study "
        f"{pareto.get('study', '?')!r}, NSGA-II Pareto sets per robot and step size",
    }
    return export_table(pareto_sets_of(pareto), policy, info, smooth=smooth)
