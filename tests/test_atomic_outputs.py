"""Every file vopf writes appears whole or not at all.

The package writes files through ``vopf_runtime._atomic`` alone (temporary file
in the same folder, fsync, rename), figures included (rendered to memory
first); a failure or an interruption part-way leaves the target as it was and
no temporary file.
"""

from __future__ import annotations

import ast
import errno
import os
from pathlib import Path

import pytest

from vopf_runtime._atomic import atomic_write_bytes, atomic_write_text

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("vopf_study", "vopf_runtime")
WRITERS = {"write_text", "write_bytes", "savefig", "dump", "savetxt", "save", "to_csv"}


def _calls(path: Path) -> list[tuple[int, str]]:
    """(line, description) of each direct file write in ``path``'s source."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
        if name == "open" and isinstance(f, ast.Name):
            mode = node.args[1] if len(node.args) > 1 else None
            for kw in node.keywords:
                if kw.arg == "mode":
                    mode = kw.value
            if isinstance(mode, ast.Constant) and set(str(mode.value)) & set("wax+"):
                found.append((node.lineno, f"open(..., {mode.value!r})"))
        elif name in WRITERS and isinstance(f, ast.Attribute):
            target = node.args[0] if node.args else None
            in_memory = isinstance(target, ast.Name) and target.id in ("buf", "buffer")
            if name == "savefig" and in_memory:
                continue  # rendered to memory, then written atomically
            if name in ("dump", "save") and isinstance(f.value, ast.Name) and f.value.id in (
                "pickle", "fig", "json"
            ):  # fmt: skip
                if name == "save" and f.value.id == "fig":
                    continue  # vopf_study.figures.study.save: atomic
                found.append((node.lineno, f"{f.value.id}.{name}(...)"))
            elif name in ("write_text", "write_bytes", "savetxt", "to_csv", "savefig"):
                found.append((node.lineno, f".{name}(...)"))
    return found


def test_every_writer_goes_through_the_atomic_helpers() -> None:
    offenders = []
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            if path.name == "_atomic.py":
                continue
            offenders += [f"{path.relative_to(REPO)}:{ln}: {what}" for ln, what in _calls(path)]
    assert offenders == [], "writes that bypass vopf_runtime._atomic:\n" + "\n".join(offenders)


def _enospc(*_: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_failed_write_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "table.json"
    atomic_write_text(target, "old, whole\n")
    monkeypatch.setattr(os, "fsync", _enospc)
    with pytest.raises(OSError) as info:
        atomic_write_bytes(target, b"new" * 100_000)
    assert info.value.errno == errno.ENOSPC
    assert info.value.filename == str(target)
    assert "cannot write the file: No space left on device; nothing was written" in str(info.value)
    assert target.read_text() == "old, whole\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.json"]


def test_an_interrupted_write_leaves_no_partial_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(_: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(tmp_path / "t.json", "{}")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_export_leaves_no_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from error_cases import _export

    argv = _export("complete")(tmp_path)  # a finished run and `vopf export ... --out t.json`
    from vopf_study.cli.main import main

    def interrupted(_: int) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", interrupted)
    assert main(argv) == 130
    monkeypatch.undo()
    assert not (tmp_path / "t.json").exists()
    assert not list(tmp_path.rglob("*.tmp"))
    assert main(argv) == 0  # the same command, not interrupted, writes it whole
    assert (tmp_path / "t.json").read_text().endswith("}\n")
