"""The runtime's law, sensing, escape, noise and kinematics, compiled: one law, two speeds.

Nothing here restates an equation. Each function is the very function of
:mod:`vopf_runtime.law`, compiled with ``numba.njit(cache=True, error_model="numpy")``; the
composition :func:`vopf_runtime.law.net_force` is compiled with its callees
rebound to their compiled twins, so the kernel and the runtime run one source.

``error_model="numpy"``: a division is compiled without numba's test for a zero
divisor (which would raise ``ZeroDivisionError``), so loops of the law have no
branch and vectorise. The law never divides by zero (every divisor is clamped or
tested first), so the results are the same bit for bit.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

from numba import njit

from vopf_runtime import dwa as _dwa
from vopf_runtime import escape as _escape
from vopf_runtime import kinematics as _kinematics
from vopf_runtime import law as _law
from vopf_runtime import memory as _memory
from vopf_runtime import monitor as _monitor
from vopf_runtime import noise as _noise
from vopf_runtime import policy as _policy
from vopf_runtime import sensing as _sensing
from vopf_study.engine import _cache

_cache.configure()  # numba's cache outside the install tree, before the first njit below

__all__ = [
    "advance",
    "attraction",
    "beam_directions",
    "beam_dropped",
    "clearance_step",
    "compose",
    "cruise",
    "disc_missed",
    "dwa_command",
    "escape_reset",
    "field",
    "headway",
    "integrate",
    "interpolate",
    "land",
    "leash",
    "lidar_ranges",
    "memory_believe",
    "memory_update",
    "monitor_start",
    "monitor_watch",
    "net_force",
    "noise_gaussian",
    "noise_uniform",
    "noisy_centre",
    "noisy_hit",
    "noisy_pose",
    "noisy_range",
    "pace",
    "ray_disc",
    "repulsion",
    "repulsion_at",
    "scan_start",
    "steer",
    "stopping_distance",
    "stopping_speed",
    "surface_distance",
    "track",
    "turn_rate",
    "virtual_force",
]


# Small functions that take arrays are inlined where the rollout calls them: a call
# that is not inlined counts a reference up and down for every array argument, two
# atomic operations each. The larger ones (the escape's steer, the loops over obstacles:
# field, _clear, free, _cast) stay calls: inlined into the rollout they cost as much
# (numba no longer prunes the counts of their row views) and compile for longer
# (measured; docs/performance.md). track calls _room with *args, which numba cannot inline.
TAKES_ARRAYS = frozenset({"reset", "interpolate", "start", "watch", "fold", "prune"})


def _jit(fn: Callable[..., Any]) -> Any:
    """``fn`` compiled: cached, numpy's error model, inlined if it takes arrays."""
    inline = "always" if fn.__name__ in TAKES_ARRAYS else "never"
    return njit(cache=True, error_model="numpy", inline=inline)(fn)


def _compile_with(fn: Callable[..., Any], **callees: Any) -> Any:
    """Compile ``fn`` with the global names in ``callees`` bound to compiled functions."""
    scope = dict(fn.__globals__)
    scope.update(callees)
    twin = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
    twin.__qualname__ = fn.__qualname__
    twin.__module__ = fn.__module__
    twin.__doc__ = fn.__doc__
    return _jit(twin)


advance = _jit(_law.advance)
attraction = _jit(_law.attraction)
repulsion_at = _jit(_law.repulsion_at)
repulsion = _compile_with(_law.repulsion, repulsion_at=repulsion_at)
virtual_force = _jit(_law.virtual_force)
compose = _compile_with(_law.compose, attraction=attraction, virtual_force=virtual_force)
field = _compile_with(_law.field, repulsion=repulsion, compose=compose)
net_force = _compile_with(_law.net_force, field=field)
ray_disc = _jit(_sensing.ray_disc)
scan_start = _jit(_sensing.scan_start)
beam_directions = _jit(_sensing.beam_directions)
surface_distance = _jit(_sensing.surface_distance)
_cast = _compile_with(_sensing._cast, ray_disc=ray_disc)
lidar_ranges = _compile_with(_sensing.lidar_ranges, _cast=_cast)
_memory_bucket = _jit(_memory._bucket)
_memory_fold = _jit(_memory.fold)
_memory_prune = _jit(_memory.prune)
memory_update = _compile_with(
    _memory.update, _bucket=_memory_bucket, fold=_memory_fold, prune=_memory_prune
)
memory_believe = _jit(_memory.believe)
steer_along = _jit(_escape._along_boundary)
escape_guard = _jit(_escape._guard)
escape_clear = _jit(_escape._clear)
escape_nearest = _jit(_escape._nearest)
escape_blocking_normal = _compile_with(_escape._blocking_normal, _nearest=escape_nearest)
escape_shortened = _compile_with(_escape._shortened, _clear=escape_clear)
escape_slide = _compile_with(
    _escape._slide,
    _nearest=escape_nearest,
    _shortened=escape_shortened,
    _blocking_normal=escape_blocking_normal,
)
land = _compile_with(
    _escape.land, _clear=escape_clear, _shortened=escape_shortened, _slide=escape_slide
)
escape_free = _compile_with(_escape.free, _nearest=escape_nearest)
escape_nearest_normal = _jit(_escape._nearest_normal)
escape_ray_clear = _compile_with(_escape._ray_clear, ray_disc=ray_disc)
escape_open_side = _compile_with(_escape._open_side, _ray_clear=escape_ray_clear)
steer = _compile_with(
    _escape.steer,
    _along_boundary=steer_along,
    _guard=escape_guard,
    free=escape_free,
    _nearest_normal=escape_nearest_normal,
    _blocking_normal=escape_blocking_normal,
    land=land,
    _open_side=escape_open_side,
)
escape_reset = _jit(_escape.reset)
escape_credit = _jit(_escape.credit)
clearance_step = _jit(_policy.clearance_step)
interpolate = _jit(_policy.interpolate)
_noise_mul32 = _jit(_noise._mul32)
_noise_hash32 = _compile_with(_noise.hash32, _mul32=_noise_mul32)
noise_uniform = _compile_with(_noise.uniform, hash32=_noise_hash32)
noise_gaussian = _compile_with(_noise.gaussian, uniform=noise_uniform)
beam_dropped = _compile_with(_noise.beam_dropped, uniform=noise_uniform)
noisy_hit = _jit(_noise.noisy_hit)
noisy_range = _compile_with(
    _noise.noisy_range, beam_dropped=beam_dropped, gaussian=noise_gaussian, noisy_hit=noisy_hit
)
disc_missed = _compile_with(_noise.disc_missed, uniform=noise_uniform)
noisy_centre = _compile_with(_noise.noisy_centre, gaussian=noise_gaussian)
noisy_pose = _compile_with(_noise.noisy_pose, gaussian=noise_gaussian)
monitor_start = _jit(_monitor.start)
monitor_watch = _jit(_monitor.watch)
_wrap = _jit(_kinematics.wrap)
_clip = _jit(_kinematics._clip)
pace = _jit(_kinematics.pace)
leash = _jit(_kinematics.leash)
cruise = _compile_with(_kinematics.cruise, clearance_step=clearance_step)
headway = _jit(_kinematics.headway)
stopping_speed = _jit(_kinematics.stopping_speed)
stopping_distance = _jit(_kinematics.stopping_distance)
_room = _compile_with(_kinematics._room, headway=headway, stopping_distance=stopping_distance)
turn_rate = _jit(_kinematics.turn_rate)
_away = _compile_with(_kinematics._away, wrap=_wrap, _clip=_clip, turn_rate=turn_rate)
track = _compile_with(
    _kinematics.track,
    wrap=_wrap,
    _clip=_clip,
    _room=_room,
    _away=_away,
    turn_rate=turn_rate,
    stopping_distance=stopping_distance,
)
integrate = _compile_with(_kinematics.integrate, wrap=_wrap)
dwa_window = _jit(_dwa.window)
_dwa_near_segment = _jit(_dwa._near_segment)
dwa_arc_clearance = _compile_with(
    _dwa.arc_clearance, integrate=integrate, _near_segment=_dwa_near_segment
)
dwa_command = _compile_with(
    _dwa.command,
    window=dwa_window,
    arc_clearance=dwa_arc_clearance,
    integrate=integrate,
    stopping_distance=stopping_distance,
    wrap=_wrap,
)
