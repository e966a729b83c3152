"""The layering rule of docs/architecture.md holds for every import in src/wmm/.

The rule is read from the table in docs/architecture.md (layer, package), so the document and
the check cannot drift apart: a module may import its own package and packages of a lower
layer only. Imports inside functions count too.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "src" / "wmm"


def layers() -> dict[str, int]:
    rows = re.findall(r"^\| (\d+) \| `(wmm\.\w+)` \|", (ROOT / "docs" / "architecture.md")
                      .read_text(), flags=re.M)
    return {package: int(layer) for layer, package in rows}


def package_of(module: str) -> str:
    """wmm.control.limits -> wmm.control; wmm.errors -> wmm.errors; wmm -> wmm."""
    return ".".join(module.split(".")[:2])


def module_name(path: Path) -> str:
    parts = path.relative_to(SOURCE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    return (SOURCE / f"{name}.py").is_file() or (SOURCE / name / "__init__.py").is_file()


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported wmm module) for every import of wmm in the file, at any depth."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "wmm":  # a submodule, or a name of the facade (wmm/__init__)
                found += [(node.lineno, f"wmm.{alias.name}" if _is_module(alias.name) else "wmm")
                          for alias in node.names]
            elif node.module.startswith("wmm."):
                found.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names
                      if alias.name.startswith("wmm.")]
        assert not (isinstance(node, ast.ImportFrom) and node.level), \
            f"{path}:{node.lineno}: relative import (use absolute wmm.* imports)"
    return found


def test_the_table_is_read():
    table = layers()
    assert table["wmm.errors"] == 0 and table["wmm.__main__"] == max(table.values())
    assert table["wmm.model"] < table["wmm.dynamics"] < table["wmm.control"] \
        < table["wmm.simulation"] < table["wmm.output"] < table["wmm.run"]


def test_every_package_has_a_layer():
    table = layers()
    packages = {package_of(module_name(p)) for p in SOURCE.rglob("*.py")} - {"wmm"}
    assert packages - set(table) == set(), "add these to docs/architecture.md"


def test_every_subpackage_says_what_it_may_import():
    for init in SOURCE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert "import" in doc and "docs/architecture.md" in doc, init


@pytest.mark.parametrize("path", sorted(SOURCE.rglob("*.py")), ids=lambda p: str(
    p.relative_to(SOURCE)))
def test_no_import_from_a_higher_or_sibling_layer(path):
    table = layers()
    source = package_of(module_name(path))
    if source == "wmm":
        return  # the facade (src/wmm/__init__.py) re-exports the public API
    found = imports(path)
    facade = [f"{path.relative_to(ROOT)}:{line}: imports the facade wmm (import from the "
              "module that defines the name)" for line, target in found if target == "wmm"]
    wrong = [f"{path.relative_to(ROOT)}:{line}: {source} (layer {table[source]}) imports "
             f"{target} (layer {table[package_of(target)]})"
             for line, target in found if target != "wmm"
             and package_of(target) != source and table[package_of(target)] >= table[source]]
    assert facade + wrong == []


def test_the_checker_catches_an_upward_import(tmp_path):
    """The rule applied to a module that imports upward is violated (the check can fail)."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from wmm.cli import main\n")
    (line, target), = imports(bad)
    assert line == 2 and layers()[package_of(target)] > layers()["wmm.model"]
