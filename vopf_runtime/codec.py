"""The parameter table as a JSON document: parse, validate, seal, dump; the shipped tables.

The format is the public contract described field by field in
``docs/runtime.md``; its JSON Schema ships as
``vopf_runtime/data/table-1.schema.json`` (:func:`table_schema`).
:func:`load_table` validates everything and raises :class:`TableError` (a
``ValueError``) naming the field path, what was expected and what was found; no
other exception escapes it. The table itself, and its lookup, is
:mod:`vopf_runtime.table`.

Standard library only.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from datetime import datetime
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

from .errors import TableError
from .errors import describe as _describe
from .escape import ESCAPE_KIND, EscapeSpec, JSONScalar, option_problem
from .kinematics import Unicycle
from .memory import Memory
from .noise import SEED_LIMIT, Noise
from .table import (
    PARAMETERS,
    POLICIES,
    SCHEMA_MAJOR,
    SCHEMA_MINOR,
    Generator,
    ParameterTable,
    ParetoPoint,
    RobotEntry,
    Smoothing,
    StepLevel,
)

__all__ = [
    "SHIPPED_TABLES",
    "content_sha256",
    "default_table",
    "dump_table",
    "load_table",
    "paper_table",
    "parse_table",
    "seal_table",
    "shipped_table",
    "table_schema",
]

_HEX64 = re.compile(r"[0-9a-f]{64}")
_DATE_TIME = re.compile(
    r"[0-9]{4}-[0-9]{2}-[0-9]{2}T.*(Z|[+-][0-9]{2}:?[0-9]{2})\Z"
)  # as the schema
_SEMVER = re.compile(r"(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)\.(0|[1-9][0-9]*)")

# --- canonical JSON and the content hash ----------------------------------------

_HASH_EXCLUDED = ("created", "content_sha256")


def _canonical(doc: Mapping[str, Any]) -> bytes:
    return json.dumps(
        doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def content_sha256(document: Mapping[str, Any]) -> str:
    """The content hash of a table document: every field but ``created`` and itself.

    sha256 (hex) of the canonical JSON (``sort_keys``, separators ``,`` and
    ``:``, UTF-8, no NaN) of the normalised document, in which every real
    number is a float written as Python's ``repr`` (``5`` becomes ``5.0``).
    The document must be valid (see :func:`load_table`).
    """
    content = {k: v for k, v in document.items() if k not in _HASH_EXCLUDED}
    return hashlib.sha256(_canonical(content)).hexdigest()


def seal_table(document: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of a table document with ``content_sha256`` (re)computed.

    Validates the document (any ``content_sha256`` it has is ignored) and
    returns it normalised, in schema order. Use it to write tables by hand.
    """
    if not isinstance(document, Mapping):
        raise TableError(
            f"seal_table(): expected a table document (a mapping); found {_describe(document)}",
            source="<argument>",
        )

    def build() -> ParameterTable:
        draft = dict(document)
        draft["content_sha256"] = "0" * 64
        return _build(draft, "<mapping>", check_hash=False)

    out = _guard(build, "<mapping>").to_json()
    out["content_sha256"] = content_sha256(out)
    return out


def _dumps_compact(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, allow_nan=False)


def dump_table(table: ParameterTable) -> str:
    """The table as JSON text: deterministic, one Pareto point per line, no NaN.

    ``load_table(dump_table(t).encode()) == t`` and :func:`parse_table` of it too.
    """
    if not isinstance(table, ParameterTable):
        raise TypeError(f"dump_table(): `table` must be a ParameterTable; got {table!r:.80}")
    doc = table.to_json()
    lines = ["{"]
    for key in ("schema_version", "generator", "created", "content_sha256", "policy", "smoothing"):
        if key in doc:
            lines.append(f"  {_dumps_compact(key)}: {_dumps_compact(doc[key])},")
    lines.append('  "robots": [')
    for ri, robot in enumerate(doc["robots"]):
        lines.append("    {")
        lines.append(f'      "robot_diameter": {_dumps_compact(robot["robot_diameter"])},')
        lines.append(f'      "safety_margin": {_dumps_compact(robot["safety_margin"])},')
        for key in ROBOT_OPTIONAL:
            if key in robot:
                lines.append(f'      "{key}": {_dumps_compact(robot[key])},')
        lines.append('      "steps": [')
        for si, step in enumerate(robot["steps"]):
            head = {k: v for k, v in step.items() if k != "pareto"}
            lines.append("        {" + _dumps_compact(head)[1:-1] + ', "pareto": [')
            pts = step["pareto"]
            for pi, p in enumerate(pts):
                comma = "," if pi + 1 < len(pts) else ""
                lines.append(f"          {_dumps_compact(p)}{comma}")
            comma = "," if si + 1 < len(robot["steps"]) else ""
            lines.append(f"        ]}}{comma}")
        lines.append("      ]")
        lines.append("    }" + ("," if ri + 1 < len(doc["robots"]) else ""))
    lines.append("  ]")
    lines.append("}")
    return "\n".join(lines) + "\n"


# --- loading and validation --------------------------------------------------------


class _Checker:
    """Field-by-field validation of one document; every failure is a TableError."""

    def __init__(self, source: str, minor: int = SCHEMA_MINOR) -> None:
        self.source = source
        self.minor = minor

    def fail(self, path: str, expected: str, found: str) -> NoReturn:
        where = path or "table"
        raise TableError(
            f"{self.source}: {where}: expected {expected}; found {found}",
            field=path,
            source=self.source,
        )

    def obj(
        self,
        path: str,
        value: Any,
        required: Sequence[str],
        optional: Sequence[str] = (),
    ) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            self.fail(path, "an object", _describe(value))
        known = (*required, *optional)
        for key in value:
            if key not in known:
                name = key if isinstance(key, str) else repr(key)
                extra = ""
                if self.minor > SCHEMA_MINOR:
                    extra = (
                        f" (this reader knows schema {SCHEMA_MAJOR}.{SCHEMA_MINOR}; "
                        f"the table's is newer)"
                    )
                self.fail(
                    _join(path, str(name)),
                    f"only the fields {', '.join(known)} in {path or 'the table'}{extra}",
                    "an unknown field",
                )
        for key in required:
            if key not in value:
                self.fail(_join(path, key), "the field to be present", "it absent")
        return value

    def number(self, path: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, "a number", _describe(value))
        try:
            x = float(value)
        except (OverflowError, ValueError):
            self.fail(path, "a finite number", "a number too large for a float")
        if not math.isfinite(x):
            self.fail(path, "a finite number", _describe(x))
        return x

    def positive(self, path: str, value: Any, what: str = "a number > 0") -> float:
        x = self.number(path, value)
        if not x > 0.0:
            self.fail(path, what, _describe(x))
        return x

    def non_negative(self, path: str, value: Any) -> float:
        x = self.number(path, value)
        if not x >= 0.0:
            self.fail(path, "a number >= 0", _describe(x))
        return x + 0.0  # -0.0 -> 0.0

    def lam(self, path: str, value: Any) -> float:
        x = self.number(path, value)
        if not 0.0 < x <= 1.0:
            self.fail(path, "a number in (0, 1]", _describe(x))
        return x

    def string(self, path: str, value: Any, *, nonempty: bool = False) -> str:
        if not isinstance(value, str):
            self.fail(path, "a string", _describe(value))
        if nonempty and not value:
            self.fail(path, "a non-empty string", "an empty string")
        return value

    def array(self, path: str, value: Any, *, nonempty: bool = True) -> Sequence[Any]:
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
            self.fail(path, "an array", _describe(value))
        if nonempty and not value:
            self.fail(path, "a non-empty array", "an empty array")
        return value


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _check_version(ck: _Checker, doc: Mapping[str, Any]) -> str:
    if "schema_version" not in doc:
        ck.fail("schema_version", "the field to be present", "it absent")
    version = ck.string("schema_version", doc["schema_version"])
    m = _SEMVER.fullmatch(version)
    if m is None:
        ck.fail("schema_version", "a semantic version MAJOR.MINOR.PATCH", _describe(version))
    major = int(m.group(1))
    if major != SCHEMA_MAJOR:
        ck.fail(
            "schema_version",
            f"major version {SCHEMA_MAJOR} ({SCHEMA_MAJOR}.x.y), the one this reader supports",
            f"{version!r} (major {major})",
        )
    ck.minor = int(m.group(2))
    return version


_TOP = ("schema_version", "generator", "created", "content_sha256", "policy", "robots")
_TOP_OPTIONAL = ("smoothing",)  # 1.2
_GEN = ("package", "version", "config_sha256", "seed", "description")
_ROBOT = ("robot_diameter", "safety_margin", "steps")
ROBOT_OPTIONAL = ("escape", "margin", "keep", "noise", "kinematics", "memory")
"""A robot entry's optional fields, in the order a table is written (1.1: escape; 1.3:
memory; 1.2 the rest)."""
_STEP = ("step_size", "lambda", "eta", "d", "alphapath", "pareto")
_STEP_OPTIONAL = ("undetermined",)  # 1.2
_SMOOTHING = ("tolerance", "undetermined_span")  # 1.2
_POINT = ("lambda", "eta", "d", "alphapath")


def _point(ck: _Checker, path: str, value: Any) -> ParetoPoint:
    p = ck.obj(path, value, _POINT)
    return ParetoPoint(
        ck.lam(_join(path, "lambda"), p["lambda"]),
        ck.positive(_join(path, "eta"), p["eta"]),
        ck.non_negative(_join(path, "d"), p["d"]),
        ck.non_negative(_join(path, "alphapath"), p["alphapath"]),
    )


def _undetermined(ck: _Checker, path: str, value: Any) -> tuple[str, ...]:
    expected = f"a list of distinct parameter names from {', '.join(PARAMETERS)}"
    raw = ck.array(path, value, nonempty=False)
    names: list[str] = []
    for i, name in enumerate(raw):
        if not isinstance(name, str) or name not in PARAMETERS:
            ck.fail(f"{path}[{i}]", f"one of {', '.join(PARAMETERS)}", _describe(name))
        if name in names:
            ck.fail(path, expected, f"{name!r} twice")
        names.append(name)
    return tuple(names)


def _smoothing(ck: _Checker, value: Any) -> Smoothing:
    m = ck.obj("smoothing", value, _SMOOTHING)
    tol = ck.non_negative("smoothing.tolerance", m["tolerance"])
    span = ck.number("smoothing.undetermined_span", m["undetermined_span"])
    if not 0.0 < span <= 1.0:
        ck.fail("smoothing.undetermined_span", "a fraction in (0, 1]", _describe(span))
    return Smoothing(tol, span)


def _step(ck: _Checker, path: str, value: Any) -> StepLevel:
    s = ck.obj(path, value, _STEP, _STEP_OPTIONAL)
    step_size = ck.positive(_join(path, "step_size"), s["step_size"], "a step size > 0 [m]")
    chosen = _point(ck, path, {k: s[k] for k in _POINT})
    raw = ck.array(_join(path, "pareto"), s["pareto"])
    pareto = tuple(_point(ck, f"{path}.pareto[{i}]", p) for i, p in enumerate(raw))
    if chosen not in pareto:
        ck.fail(
            path,
            "the chosen (lambda, eta, d, alphapath) to be one of the points of its `pareto` set",
            f"({chosen.lam!r}, {chosen.eta!r}, {chosen.d!r}, {chosen.alphapath!r}) in none of "
            f"its {len(pareto)} points",
        )
    undetermined: tuple[str, ...] = ()
    if "undetermined" in s:
        undetermined = _undetermined(ck, _join(path, "undetermined"), s["undetermined"])
    return StepLevel(
        step_size, chosen.lam, chosen.eta, chosen.d, chosen.alphapath, pareto, undetermined
    )


def _escape(ck: _Checker, path: str, value: Any) -> EscapeSpec:
    if not isinstance(value, Mapping):
        ck.fail(path, "an object with a string `kind`", _describe(value))
    if "kind" not in value:
        ck.fail(_join(path, "kind"), "the field to be present", "it absent")
    kind = ck.string(_join(path, "kind"), value["kind"], nonempty=True)
    options: list[tuple[str, JSONScalar]] = []
    for key in value:
        if not isinstance(key, str):
            ck.fail(path, "string field names", _describe(key))
        if key == "kind":
            continue
        v = value[key]
        sub = _join(path, key)
        if v is None or isinstance(v, (bool, str)):
            options.append((key, v))
        elif isinstance(v, (int, float)):
            options.append((key, ck.number(sub, v)))
        else:
            ck.fail(sub, "a string, number, boolean or null", _describe(v))
        if kind == ESCAPE_KIND:
            problem = option_problem(key, v)
            if problem is not None:
                ck.fail(sub, *problem)
    return EscapeSpec(kind, tuple(sorted(options)))


def _robot(ck: _Checker, path: str, value: Any) -> RobotEntry:
    r = ck.obj(path, value, _ROBOT, ROBOT_OPTIONAL)
    diameter = ck.positive(_join(path, "robot_diameter"), r["robot_diameter"], "a diameter > 0 [m]")
    margin = ck.non_negative(_join(path, "safety_margin"), r["safety_margin"])
    raw = ck.array(_join(path, "steps"), r["steps"])
    steps = tuple(_step(ck, f"{path}.steps[{i}]", s) for i, s in enumerate(raw))
    for i in range(1, len(steps)):
        if not steps[i].step_size > steps[i - 1].step_size:
            ck.fail(
                f"{path}.steps[{i}].step_size",
                f"step sizes strictly increasing: a step size > {steps[i - 1].step_size!r} "
                f"(that of steps[{i - 1}])",
                _describe(steps[i].step_size),
            )
    escape = None
    if "escape" in r and r["escape"] is not None:
        escape = _escape(ck, _join(path, "escape"), r["escape"])
    keeps = [0.0, 0.0]
    for i, key in enumerate(("margin", "keep")):
        if key in r:
            keeps[i] = ck.non_negative(_join(path, key), r[key])
    noise = None
    if "noise" in r and r["noise"] is not None:
        noise = _noise(ck, _join(path, "noise"), r["noise"])
    kinematics = None
    if "kinematics" in r and r["kinematics"] is not None:
        kinematics = _kinematics(ck, _join(path, "kinematics"), r["kinematics"])
    memory = None
    if "memory" in r and r["memory"] is not None:
        memory = _memory(ck, _join(path, "memory"), r["memory"])
    return RobotEntry(
        diameter, margin, steps, escape, keeps[0], keeps[1], noise, kinematics, memory
    )


_MEMORY = ("depth", "gate", "forget", "pose_gain")


def _memory(ck: _Checker, path: str, value: Any) -> Memory:
    """An entry's disc memory (schema 1.3): the parameters of vopf_runtime.memory.Memory."""
    m = ck.obj(path, value, _MEMORY)
    counts = []
    for key, low in (("depth", 1), ("forget", 0)):
        v = m[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            ck.fail(_join(path, key), f"an integer >= {low}", _describe(v))
        counts.append(v)
    gate = ck.positive(_join(path, "gate"), m["gate"], "a distance > 0 [m]")
    gain = ck.number(_join(path, "pose_gain"), m["pose_gain"])
    if not 0.0 < gain <= 1.0:
        ck.fail(_join(path, "pose_gain"), "a weight in (0, 1]", _describe(gain))
    return Memory(depth=counts[0], gate=gate, forget=counts[1], pose_gain=gain)


_UNICYCLE = ("max_speed", "max_turn_rate", "max_accel", "max_turn_accel", "control_period")
_UNITS = ("[m/s]", "[rad/s]", "[m/s^2]", "[rad/s^2]", "[s]")


def _kinematics(ck: _Checker, path: str, value: Any) -> Unicycle:
    """An entry's robot model, a unicycle's limits (an entry without one is holonomic)."""
    if not isinstance(value, Mapping):
        ck.fail(path, 'an object with `model` "unicycle"', _describe(value))
    if "model" not in value:
        ck.fail(_join(path, "model"), "the field to be present", "it absent")
    if value["model"] != "unicycle":
        ck.fail(
            _join(path, "model"),
            '"unicycle" (an entry without `kinematics` is holonomic)',
            _describe(value["model"]),
        )
    k = ck.obj(path, value, ("model", *_UNICYCLE))
    limits = [
        ck.positive(_join(path, key), k[key], f"a number > 0 {unit}")
        for key, unit in zip(_UNICYCLE, _UNITS, strict=True)
    ]
    return Unicycle(*limits)


_NOISE = ("range_sigma", "dropout", "pose_sigma", "seed")


def _noise(ck: _Checker, path: str, value: Any) -> Noise:
    n = ck.obj(path, value, _NOISE)
    range_sigma = ck.non_negative(_join(path, "range_sigma"), n["range_sigma"])
    dropout = ck.number(_join(path, "dropout"), n["dropout"])
    if not 0.0 <= dropout < 1.0:
        ck.fail(_join(path, "dropout"), "a probability in [0, 1)", _describe(dropout))
    pose_sigma = ck.non_negative(_join(path, "pose_sigma"), n["pose_sigma"])
    seed = n["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
        ck.fail(_join(path, "seed"), "an integer in [0, 2**32)", _describe(seed))
    return Noise(range_sigma, dropout + 0.0, pose_sigma, int(seed))


def _generator(ck: _Checker, value: Any) -> Generator:
    g = ck.obj("generator", value, _GEN)
    config = ck.string("generator.config_sha256", g["config_sha256"])
    if not _HEX64.fullmatch(config):
        ck.fail("generator.config_sha256", "64 lowercase hexadecimal digits", _describe(config))
    seed = g["seed"]
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        ck.fail("generator.seed", "an integer >= 0 or null", _describe(seed))
    return Generator(
        ck.string("generator.package", g["package"], nonempty=True),
        ck.string("generator.version", g["version"], nonempty=True),
        config,
        None if seed is None else int(seed),
        ck.string("generator.description", g["description"]),
    )


def _created(ck: _Checker, value: Any) -> str:
    text = ck.string("created", value)
    try:
        when = datetime.fromisoformat(text)
    except ValueError:
        when = None
    if when is None or when.tzinfo is None or not _DATE_TIME.match(text):
        ck.fail("created", "an ISO 8601 date-time with a time zone", _describe(text))
    return text


def _build(doc: Any, source: str, *, check_hash: bool = True) -> ParameterTable:
    ck = _Checker(source)
    if not isinstance(doc, Mapping):
        ck.fail("", "a JSON object", _describe(doc))
    version = _check_version(ck, doc)
    ck.obj("", doc, _TOP, _TOP_OPTIONAL)
    generator = _generator(ck, doc["generator"])
    created = _created(ck, doc["created"])
    given = ck.string("content_sha256", doc["content_sha256"])
    if not _HEX64.fullmatch(given):
        ck.fail("content_sha256", "64 lowercase hexadecimal digits", _describe(given))
    policy = ck.string("policy", doc["policy"])
    if policy not in POLICIES:
        ck.fail("policy", f"one of {', '.join(POLICIES)}", _describe(policy))
    smoothing = _smoothing(ck, doc["smoothing"]) if "smoothing" in doc else None
    raw = ck.array("robots", doc["robots"])
    robots = tuple(_robot(ck, f"robots[{i}]", r) for i, r in enumerate(raw))
    for i in range(1, len(robots)):
        if not robots[i].robot_diameter > robots[i - 1].robot_diameter:
            ck.fail(
                f"robots[{i}].robot_diameter",
                f"robot diameters strictly increasing: a diameter > "
                f"{robots[i - 1].robot_diameter!r} (that of robots[{i - 1}])",
                _describe(robots[i].robot_diameter),
            )
    table = ParameterTable(version, policy, generator, created, robots, given, smoothing)
    if check_hash:
        actual = content_sha256(table.to_json())
        if actual != given:
            ck.fail(
                "content_sha256",
                f"{actual} (the sha256 of the table's content; was the table edited? "
                f"vopf_runtime.seal_table recomputes it)",
                repr(given),
            )
    return table


class _JSONDefect(Exception):
    def __init__(self, expected: str, found: str) -> None:
        super().__init__(expected, found)
        self.expected = expected
        self.found = found


def _reject_constant(name: str) -> NoReturn:
    raise _JSONDefect("finite numbers only", f"{name} (not a JSON number)")


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise _JSONDefect("finite numbers only", f"{text[:40]} (beyond the range of a float)")
    return x


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _JSONDefect("each field once per object", f"{key[:40]!r} twice")
        out[key] = value
    return out


def _decode(data: bytes, source: str) -> Any:
    ck = _Checker(source)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        ck.fail("", "UTF-8 JSON text", f"a byte that is not UTF-8 at offset {exc.start}")
    try:
        return json.loads(
            text,
            parse_constant=_reject_constant,
            parse_float=_finite_float,
            object_pairs_hook=_unique_keys,
        )
    except json.JSONDecodeError as exc:
        ck.fail("", "valid JSON", f"{exc.msg} at line {exc.lineno} column {exc.colno}")
    except _JSONDefect as exc:
        ck.fail("", exc.expected, exc.found)
    except RecursionError:
        ck.fail("", "valid JSON of reasonable depth", "arrays or objects nested too deep")
    except ValueError as exc:  # e.g. an integer of more digits than int() converts
        ck.fail("", "valid JSON numbers", str(exc))


def _guard(fn: Callable[[], ParameterTable], source: str) -> ParameterTable:
    try:
        return fn()
    except TableError:
        raise
    except RecursionError:
        raise TableError(
            f"{source}: table: expected a document of reasonable depth; found one nested too deep",
            source=source,
        ) from None
    except Exception as exc:  # a hostile Mapping or sequence: still one error type
        raise TableError(
            f"{source}: table: expected a table document; reading it failed with "
            f"{type(exc).__name__}: {exc}",
            source=source,
        ) from exc


def load_table(
    source: str | os.PathLike[str] | bytes | bytearray | Mapping[str, Any],
) -> ParameterTable:
    """Read and validate a table from a file path, JSON bytes or a decoded mapping.

    A ``str`` or path-like is a file path; ``bytes`` are the JSON text itself
    (see also :func:`parse_table`); a ``Mapping`` is an already decoded
    document. Every defect raises :class:`TableError` naming the field path,
    what was expected and what was found: unreadable files, invalid JSON,
    NaN or infinite numbers, duplicate, missing or unknown fields, wrong types,
    values out of range, step sizes or diameters not strictly increasing, a
    chosen point not in its Pareto set, an unknown schema major version, a
    ``content_sha256`` that does not match. No other exception escapes.
    """
    if isinstance(source, Mapping):
        return _guard(lambda: _build(source, "<mapping>"), "<mapping>")
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        return _guard(lambda: _build(_decode(data, "<bytes>"), "<bytes>"), "<bytes>")
    if isinstance(source, (str, os.PathLike)):
        try:
            name = os.fsdecode(source)
        except (TypeError, ValueError):
            name = repr(source)
        try:
            data = Path(source).read_bytes()
        except (OSError, ValueError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            raise TableError(
                f"{name}: expected a readable table file; found it unreadable: {reason}",
                source=name,
            ) from None
        return _guard(lambda: _build(_decode(data, name), name), name)
    raise TableError(
        f"load_table(): expected a file path, JSON bytes or a mapping; found {_describe(source)}",
        source="<argument>",
    )


def parse_table(text: str | bytes) -> ParameterTable:
    """:func:`load_table` of a table's JSON text (``str`` or ``bytes``)."""
    if isinstance(text, str):
        try:
            data = text.encode("utf-8")
        except UnicodeEncodeError:
            raise TableError(
                "<text>: table: expected UTF-8 encodable text; found lone surrogates",
                source="<text>",
            ) from None
        return _guard(lambda: _build(_decode(data, "<text>"), "<text>"), "<text>")
    return load_table(text)


# --- shipped data ------------------------------------------------------------------


@lru_cache(maxsize=1)
def table_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the table format, shipped with the package."""
    text = resources.files("vopf_runtime").joinpath("data/table-1.schema.json").read_text("utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


SHIPPED_TABLES = {
    "default": "default-table.json",
    "default-lidar": "default-lidar-table.json",
    "default-unicycle": "default-unicycle-table.json",
    "paper": "paper-table.json",
}


@lru_cache(maxsize=4)
def shipped_table(name: str) -> ParameterTable:
    """A table shipped in the package by name: ``"default"``, ``"default-lidar"``,
    ``"default-unicycle"`` or ``"paper"``.

    ``default`` is trained on BARN with disc sensing, ``default-lidar`` the same
    with lidar sensing (a lidar's many hits each repel as a point obstacle, so
    it wants a far smaller eta), ``default-unicycle`` with lidar sensing and a
    differential-drive robot (0.4 and 0.5 m, studies/barn_train_unicycle.toml),
    ``paper`` on the paper's test case.

    Raises :class:`TableError` for another name, or if the package data is
    missing or damaged.
    """
    if name not in SHIPPED_TABLES:
        raise TableError(
            f"shipped table: expected one of {sorted(SHIPPED_TABLES)}; found {name!r}",
            source="shipped",
        )
    file = SHIPPED_TABLES[name]
    ref = resources.files("vopf_runtime").joinpath(f"data/{file}")
    try:
        data = ref.read_bytes()
    except OSError as exc:
        raise TableError(
            f"vopf_runtime/data/{file}: expected the shipped {name} table; "
            f"found it unreadable: {exc.strerror or exc}",
            source=file,
        ) from None
    return load_table(data)


def default_table() -> ParameterTable:
    """The default table shipped in the package (``vopf_runtime/data/default-table.json``).

    Trained on BARN worlds with the local-minimum escape on (``studies/barn_train.toml``);
    its ``generator.description`` says how it was made.
    """
    return shipped_table("default")


def paper_table() -> ParameterTable:
    """The paper-case table: ``data/paper-table.json``, made by ``studies/paper_table.toml``."""
    return shipped_table("paper")
