"""vopf_runtime: the virtual-obstacle potential field for a robot controller.

Standard library only. The force law (Shehata & Schlattmann, eqs. 1-4) lives in
:mod:`vopf_runtime.law`; :func:`total_force` is its validating front door. The
study's answer arrives as a parameter table (:mod:`vopf_runtime.table`, read by
:mod:`vopf_runtime.codec`: :func:`load_table`, :func:`default_table`), which a :class:`Controller`
(:mod:`vopf_runtime.controller`) consults at every step, with the local-minimum
escape of :mod:`vopf_runtime.escape` (:class:`Escape`) when the table or the
caller switches it on, and the disc memory of :mod:`vopf_runtime.memory`
(:class:`Memory`) when the caller does; :func:`scan_to_points` turns a lidar scan
into the points it takes. See docs/runtime.md.
"""

from __future__ import annotations

from collections.abc import Sequence

from . import _checks
from .codec import (
    default_table,
    dump_table,
    load_table,
    paper_table,
    parse_table,
    seal_table,
    shipped_table,
    table_schema,
)
from .controller import Command, Controller, StepResult
from .errors import TableError
from .escape import Escape
from .kinematics import Unicycle
from .law import RHO0_DEFAULT, RHO_FLOOR, ZETA_DEFAULT, net_force
from .memory import Memory
from .sensing import scan_to_points
from .table import SCHEMA_VERSION, ParameterTable, Params

__version__ = "0.1.0"

__all__ = [
    "RHO0_DEFAULT",
    "RHO_FLOOR",
    "SCHEMA_VERSION",
    "ZETA_DEFAULT",
    "Command",
    "Controller",
    "Escape",
    "Memory",
    "ParameterTable",
    "Params",
    "StepResult",
    "TableError",
    "Unicycle",
    "__version__",
    "default_table",
    "dump_table",
    "load_table",
    "paper_table",
    "parse_table",
    "scan_to_points",
    "seal_table",
    "shipped_table",
    "table_schema",
    "total_force",
]


def total_force(
    q: Sequence[float],
    goal: Sequence[float],
    obstacles: Sequence[Sequence[float]],
    lam: float,
    eta: float,
    *,
    zeta: float = ZETA_DEFAULT,
    rho0: float = RHO0_DEFAULT,
    virtual: bool = True,
) -> tuple[float, float]:
    """Total force on a robot at ``q`` (eqs. 1-4), as ``(fx, fy)``.

    ``obstacles`` are ``(x, y, radius)`` discs [m] (radius 0: a point);
    ``lam`` > 0 is the robot-size factor of eq. 3, ``eta`` >= 0 the repulsion
    gain of eqs. 2-3, ``zeta`` >= 0 the attraction gain of eq. 1 and ``rho0``
    > 0 the distance of influence [m]. ``virtual=False`` gives the classical
    field without the virtual obstacle. Raises ``ValueError`` naming any bad
    argument.
    """
    where = "total_force()"
    qx, qy = _checks.point(where, "q", q)
    gx, gy = _checks.point(where, "goal", goal)
    discs = _checks.discs(where, "obstacles", obstacles)
    lam_ = _checks.positive(where, "lam", lam)
    eta_ = _checks.non_negative(where, "eta", eta)
    zeta_ = _checks.non_negative(where, "zeta", zeta)
    rho0_ = _checks.positive(where, "rho0", rho0)
    fx, fy, _ = net_force(qx, qy, gx, gy, discs, lam_, eta_, zeta_, rho0_, bool(virtual))
    return fx, fy
