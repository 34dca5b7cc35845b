"""The architecture holds: import-linter's contracts, no import cycle, light entry points.

The contracts (pyproject.toml, ``[tool.importlinter]``) put ``vopf_study`` in
layers with the command line on top, keep ``vopf_runtime`` free of
``vopf_study`` and of third-party packages, and layer the runtime itself;
docs/architecture.md draws them. The figures come from
``docs/scripts/architecture.py``, which this file also runs.
"""

from __future__ import annotations

import ast
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _architecture():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(
        "architecture", REPO / "docs" / "scripts" / "architecture.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_import_linter_contracts_are_kept() -> None:
    exe = shutil.which("lint-imports")
    assert exe is not None, "lint-imports not found: install the dev extra (import-linter)"
    done = subprocess.run([exe], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "BROKEN" not in done.stdout
    assert "Contracts: 4 kept, 0 broken." in done.stdout, done.stdout  # every contract ran


def test_no_import_cycle_in_either_package() -> None:
    arch = _architecture()
    cycles = arch.strongly_connected(arch.build_graph())
    assert cycles == []


def _import_groups(tree: ast.AST) -> list[tuple[int, int]]:
    """(first line, last line) of each run of consecutive import statements in a function
    body (a ``try:`` whose body starts with imports counts as part of the run)."""
    groups = []
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for block in ast.walk(fn):
            body = getattr(block, "body", None)
            if not isinstance(body, list):
                continue
            run: list[ast.stmt] = []
            for stmt in [*body, None]:
                if isinstance(stmt, ast.Import | ast.ImportFrom):
                    run.append(stmt)
                    continue
                if run:
                    groups.append((run[0].lineno, run[-1].end_lineno or run[-1].lineno))
                run = []
    return groups


def test_every_import_inside_a_function_says_why() -> None:
    """An import inside a function only keeps a heavy dependency off a light path, and says so:
    a comment on the line above the run of imports (or the ``try:`` before it), or on one of
    its lines."""
    silent = []
    for package in ("vopf_study", "vopf_runtime"):
        for path in sorted((REPO / package).rglob("*.py")):
            text = path.read_text(encoding="utf-8")
            lines = text.splitlines()
            for first, last in _import_groups(ast.parse(text)):
                above = first - 2
                while above >= 0 and lines[above].strip() in ("try:", ""):
                    above -= 1
                window = lines[max(0, above) : last]
                if not any("#" in line for line in window):
                    silent.append(f"{path.relative_to(REPO)}:{first}")
    assert silent == []


def test_cli_help_loads_nothing_heavy() -> None:
    """`vopf --help` and building the parser import neither numpy nor numba nor matplotlib."""
    code = (
        "import sys, contextlib, io\n"
        "from vopf_study.cli.main import build_parser\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    build_parser().parse_args(['--help'])\n"
        "heavy = sorted({m.partition('.')[0] for m in sys.modules} & "
        "{'numpy', 'numba', 'matplotlib', 'pymoo', 'irsim', 'distributed'})\n"
        "print(','.join(heavy))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""


@pytest.mark.parametrize("name", ["simulate", "Scene", "SEC_3_4", "evaluate_batch"])
def test_public_names_stay_where_users_import_them(name: str) -> None:
    import vopf_study

    assert name in vopf_study.__all__
    assert getattr(vopf_study, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        vopf_study.nonesuch  # noqa: B018
