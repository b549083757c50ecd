"""The layering the README's Architecture section states: ``sim`` never imports ``ems``, no two modules
import each other (directly or round a longer cycle), and every strategy the studies name comes from the
one registry. Read from the sources with ``ast``, so lazy imports inside functions count too."""
import ast
from pathlib import Path

import pytest

from ems import registry
from ems.studies import compare

ROOT = Path(__file__).resolve().parent.parent


def _modules():
    for pkg in ("sim", "ems"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path


def _imports(path: Path, name: str) -> set[str]:
    """Project modules that ``path`` imports, anywhere in it."""
    out = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] in ("sim", "ems")}


MODULES = dict(_modules())
GRAPH = {name: {m for m in _imports(path, name) if m in MODULES and m != name} for name, path in MODULES.items()}


def test_sim_never_imports_ems():
    offenders = sorted(f"{name} imports {m}" for name, deps in GRAPH.items() if name.split(".")[0] == "sim"
                       for m in deps if m.split(".")[0] == "ems")
    assert not offenders, offenders


def test_no_import_cycles():
    """Depth-first search for a back edge; a package's ``__init__`` re-exporting its own modules is not a
    cycle of two modules' logic, so edges from a package to its own sub-modules are left out."""
    def deps(name):
        return {m for m in GRAPH[name] if not m.startswith(name + ".")}
    state, path = {}, []

    def visit(n):
        state[n] = "open"
        path.append(n)
        for m in deps(n):
            if state.get(m) == "open":
                raise AssertionError("import cycle: " + " -> ".join(path[path.index(m):] + [m]))
            if m not in state:
                visit(m)
        path.pop()
        state[n] = "done"
    for n in sorted(GRAPH):
        if n not in state:
            visit(n)


def test_the_studies_take_their_strategies_from_the_registry():
    assert compare.STRATEGIES == registry.names()
    assert set(compare.RULES) | set(compare.ON_BASELINE) == set(registry.names("rule"))
    with pytest.raises(ValueError, match="unknown strategy 'nope'"):
        registry.get("nope")


def test_a_controller_without_a_registered_decision_is_a_clear_error(hybrid744):
    """The compiled switch picks the decision by the parameters' class; an unregistered class is caught
    before anything compiles, with the class named."""
    from typing import NamedTuple

    import numpy as np

    from sim.cases import load_duty
    from sim.simulator import simulate

    class Unknown(NamedTuple):
        x: float

    class Stray:
        name = "stray"

        def parameters(self):
            return Unknown(1.0)

        def initial_state(self):
            return np.zeros(1)

        def engine_on_at_start(self):
            return False
    with pytest.raises(TypeError, match="Unknown.*no registered decision"):
        simulate(hybrid744, load_duty(ROOT / "cases" / "duties" / "duty5.toml"), Stray())
