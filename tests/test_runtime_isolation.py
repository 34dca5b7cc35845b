"""Importing and using vopf_runtime needs the standard library alone."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent(
    """
    import sys

    sys.path.insert(0, sys.argv[1])  # this checkout (-I drops the current directory)
    before = set(sys.modules)  # what site's .pth files loaded at start-up

    class Blocker:
        # Refuse every module outside the standard library and vopf_runtime.
        def find_spec(self, name, path=None, target=None):
            top = name.partition(".")[0]
            if top in sys.stdlib_module_names or top == "vopf_runtime":
                return None
            raise ImportError(f"blocked third-party import: {name}")

    sys.meta_path.insert(0, Blocker())
    try:
        import numpy  # noqa: F401
    except ImportError:
        pass
    else:
        raise SystemExit("numpy was importable: the blocker does not work")

    import vopf_runtime
    from vopf_runtime import Controller, default_table, dump_table, load_table, table_schema

    table = default_table()
    assert load_table(dump_table(table).encode()) == table
    table_schema()
    c = Controller(table, 0.2)
    q = (0.5, 1.0)
    for _ in range(100):
        r = c.step(q, (2.0, 1.0), [(1.5, 1.1)], 0.1)
        q = r.position
        if r.status == "reached":
            break
    assert r.status == "reached", r
    # the escape and a lidar scan, as a robot runs them
    c = Controller(table, 0.2, escape=vopf_runtime.Escape(window=0.5))
    q = (0.0, 0.0)
    wall = [(1.0, 0.1 * k, 0.1) for k in range(-10, 11)]
    for _ in range(400):
        rays = [0.0] * 360
        ux = [0.0] * 360
        uy = [0.0] * 360
        from vopf_runtime import sensing
        sensing.beam_directions(0.0, sensing.LIDAR_RESOLUTION_DEFAULT, ux, uy)
        sensing.lidar_ranges(q[0], q[1], wall, len(wall), 0.0, sensing.LIDAR_RESOLUTION_DEFAULT,
                             c.reach, ux, uy, rays)
        points = vopf_runtime.scan_to_points(q[0], q[1], 0.0, 0.0,
                                             sensing.LIDAR_RESOLUTION_DEFAULT, rays, c.reach)
        r = c.step(q, (3.0, 0.0), points, 0.05)
        q = r.position
        if r.status == "reached":
            break
    assert r.status == "reached" and r.escapes >= 1, r
    third = sorted(
        m for m in set(sys.modules) - before
        if m.partition(".")[0] not in sys.stdlib_module_names and not m.startswith("vopf_runtime")
    )
    assert not third, third
    print("ok", vopf_runtime.__file__)
    """
)


def test_runtime_imports_and_runs_without_third_party_modules() -> None:
    out = subprocess.run(
        [sys.executable, "-I", "-c", SCRIPT, str(REPO)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok ")
    assert str(REPO / "vopf_runtime") in out.stdout  # this checkout, not an installed copy
