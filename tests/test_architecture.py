"""The architecture holds: import-linter's contracts, no import cycle, light entry points.

The contracts (pyproject.toml, ``[tool.importlinter]``) put ``vopf_study`` in
layers with the command line on top, keep ``vopf_runtime`` free of
``vopf_study`` and of third-party packages, and layer the runtime itself;
docs/architecture.md draws them. The figures come from
``docs/scripts/architecture.py``, which this file also runs.
"""

from __future__ import annotations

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


def test_every_import_inside_a_function_says_why() -> None:
    """An import inside a function only keeps a heavy dependency off a light path, and says so."""
    arch = _architecture()
    silent = []
    for rel, line, name in arch.imports_in_functions():
        lines = (REPO / rel).read_text(encoding="utf-8").splitlines()
        # the import's line and the block of imports and comments right above it
        k = line - 1
        while k > 0 and (
            not lines[k - 1].strip()
            or lines[k - 1].strip().startswith(("#", "from ", "import ", ")", "try:"))
        ):
            k -= 1
        if not any("#" in text for text in lines[k:line]):
            silent.append(f"{rel}:{line} {name}")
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
