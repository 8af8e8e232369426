"""The import layering of the packages (paper Fig. 1: the planner and the truck it drives apart).

Every import statement of every source file is read with ``ast`` (also imports inside functions,
relative imports, and ``importlib.import_module`` / ``__import__`` of a literal name), so a rule
holds whether or not the import runs in a given test.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def module_name(path: Path) -> str:
    """``agv_core/plant/model.py`` -> ``agv_core.plant.model`` (a package: its ``__init__``)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported(source: str, module: str, is_package: bool = False) -> Iterator[str]:
    """The absolute names a module's source imports: ``import a.b`` gives ``a.b``, ``from a
    import b`` gives ``a.b`` (a submodule or a name of ``a``), ``from . import b`` is resolved
    against ``module``."""
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                yield base if alias.name == "*" else f"{base}.{alias.name}"
        elif isinstance(node, ast.Call) and _is_dynamic_import(node.func) and node.args:
            first = node.args[0]
            if isinstance(first, ast.Constant) and isinstance(first.value, str):
                yield first.value


def _is_dynamic_import(func: ast.expr) -> bool:
    return (isinstance(func, ast.Name) and func.id == "__import__") or (
        isinstance(func, ast.Attribute) and func.attr == "import_module"
    )


def within(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def imports_of(folder: str) -> dict[str, set[str]]:
    """Every module under ``folder`` (relative to the repository) and the names it imports."""
    found = {}
    for path in sorted((ROOT / folder).rglob("*.py")):
        module = module_name(path)
        source = path.read_text(encoding="utf-8")
        found[module] = set(imported(source, module, path.name == "__init__.py"))
    assert found, f"no sources under {folder}"
    return found


def offending(folder: str, forbidden: tuple[str, ...]) -> list[str]:
    """``module -> name`` for each import under ``folder`` of a forbidden package."""
    return [
        f"{module} -> {name}"
        for module, names in imports_of(folder).items()
        for name in sorted(names)
        if any(within(name, package) for package in forbidden)
    ]


def outside(folder: str, allowed: tuple[str, ...]) -> list[str]:
    """``module -> name`` for each ``agv_core`` import under ``folder`` not in ``allowed``."""
    return [
        f"{module} -> {name}"
        for module, names in imports_of(folder).items()
        for name in sorted(names)
        if within(name, "agv_core") and not any(within(name, package) for package in allowed)
    ]


@pytest.mark.parametrize(
    ("folder", "forbidden"),
    [
        ("agv_core/planning", ("agv_core.plant",)),
        ("agv_core/regions", ("agv_core.vehicle", "agv_core.planning")),
        ("agv_core/vehicle", ("agv_core.plant",)),
        ("agv_core", ("app", "viser")),
        ("bench", ("tests",)),
    ],
)
def test_package_does_not_import(folder: str, forbidden: tuple[str, ...]) -> None:
    assert offending(folder, forbidden) == []


def test_the_plant_uses_only_the_vehicle_codegen_and_checks() -> None:
    allowed = ("agv_core.plant", "agv_core.vehicle", "agv_core.codegen", "agv_core.checks")
    assert outside("agv_core/plant", allowed) == []


def test_the_scan_sees_the_imports_that_are_there() -> None:
    # The closed loop drives the plant with the planner: both edges must be found.
    sim = imports_of("agv_core/sim")["agv_core.sim.closed_loop"]
    assert "agv_core.plant.plant.Plant" in sim
    assert "agv_core.planning.planner.Planner" in sim
    assert offending("agv_core/sim", ("agv_core.plant",))


def test_nested_relative_and_dynamic_imports_are_resolved() -> None:
    source = (
        "import importlib\n"
        "def late():\n"
        "    from agv_core.plant.plant import Plant\n"
        "    from ..plant import model\n"
        "    from . import ocp\n"
        "    return importlib.import_module('viser'), __import__('app.cli')\n"
    )
    names = set(imported(source, "agv_core.planning.background"))
    assert names == {
        "importlib",
        "agv_core.plant.plant.Plant",
        "agv_core.plant.model",
        "agv_core.planning.ocp",
        "viser",
        "app.cli",
    }
    assert set(imported("from . import model", "agv_core.plant", is_package=True)) == {
        "agv_core.plant.model"
    }
