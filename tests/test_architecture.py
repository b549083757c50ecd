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


def _imports(path: Path) -> set[str]:
    """Project modules that ``path`` imports, anywhere in it (the project imports absolutely only)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import of {node.module!r}"
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] in ("sim", "ems")}


MODULES = dict(_modules())
GRAPH = {name: {m for m in _imports(path) if m in MODULES and m != name} for name, path in MODULES.items()}


def test_sim_never_imports_ems():
    offenders = sorted(f"{name} imports {m}" for name, deps in GRAPH.items() if name.split(".")[0] == "sim"
                       for m in deps if m.split(".")[0] == "ems")
    assert not offenders, offenders


def find_cycle(graph: dict) -> list | None:
    """A cycle of the import graph as a list of modules (first == last), or None. A package's edges to its
    own sub-modules (an ``__init__`` re-exporting them) are left out: they are no cycle of two modules'
    logic."""
    state, path = {}, []

    def visit(n):
        state[n] = "open"
        path.append(n)
        for m in sorted(d for d in graph[n] if not d.startswith(n + ".")):
            if state.get(m) == "open":
                return path[path.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = "done"
        return None
    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_no_import_cycles():
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH))


def test_the_cycle_search_finds_a_cycle_round_three_modules():
    """The check above can fail: the old sweep <-> sweep_figures cycle, and one round three modules; a
    package re-exporting its own sub-module is not one."""
    assert find_cycle({"ems.sweep": {"ems.sweep_figures"}, "ems.sweep_figures": {"ems.sweep"}}) == \
        ["ems.sweep", "ems.sweep_figures", "ems.sweep"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"sim": {"sim.plant"}, "sim.plant": {"sim"}}) is None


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
