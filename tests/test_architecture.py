"""The README's Architecture, checked on the source: vtg_gym's layers import only the layers above them,
and no two packages import each other (world/ and traffic/ included; agents/ too)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: vtg_gym's top-level modules and packages by layer (README "Architecture"); shared helpers are layer 1.
LAYERS = {
    1: ["town", "routing", "vehicles", "sensors", "render", "weather", "traffic", "world", "geometry", "assets_path",
        "strict", "atomic", "progress", "cli_main", "collision", "outcome", "bullet"],
    2: ["envs", "wrappers"],
    3: ["expert", "agent", "sb3_agent"],
    4: ["jobs", "collect", "benchmark", "dataset"],
    5: ["tools", "report"],
}
LAYER_OF = {name: layer for layer, names in LAYERS.items() for name in names}
IMPORT = re.compile(r"^\s*(?:from|import) (vtg_gym|agents)\.(\w+)", re.M)


def _imports(package: str) -> dict[str, set[str]]:
    """{top-level module of ``package``: the top-level modules of ``package`` it imports}."""
    graph: dict[str, set[str]] = {}
    for f in (ROOT / package).rglob("*.py"):
        top = f.relative_to(ROOT / package).parts[0].removesuffix(".py")
        if top == "__init__":
            continue
        graph.setdefault(top, set())
        graph[top] |= {m for pkg, m in IMPORT.findall(f.read_text()) if pkg == package and m != top}
    return graph


def test_every_vtg_gym_module_has_a_layer():
    assert set(_imports("vtg_gym")) <= set(LAYER_OF), set(_imports("vtg_gym")) - set(LAYER_OF)


def test_layers_import_only_the_layers_above_them():
    wrong = [(m, dep) for m, deps in _imports("vtg_gym").items() for dep in deps
             if dep in LAYER_OF and LAYER_OF[dep] > LAYER_OF[m]]
    assert not wrong, f"imports from a lower layer: {wrong}"


def test_no_two_packages_import_each_other():
    for package in ("vtg_gym", "agents"):
        graph = _imports(package)
        both = sorted({tuple(sorted((a, b))) for a, deps in graph.items() for b in deps if a in graph.get(b, set())})
        assert not both, f"{package}: packages that import each other: {both}"
