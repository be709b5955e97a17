"""The house (#34): layers that import one way, keys in one place, physics free of files, results by
name. The layering is read from the package's own imports, as an import-graph tool draws it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from conftest import CONFIGS

import ridecalc
from ridecalc.analysis import setups
from ridecalc.errors import InputError
from ridecalc.input import keys

PKG = Path(ridecalc.__file__).resolve().parent
# bottom first; a module's layer is its first part under the package (a folder or a top-level module)
LAYERS = [{"errors", "privatedir", "install", "kernel_cache", "examples", "limits"}, {"input"}, {"physics"},
          {"analysis"}, {"output"}, {"api", "__init__"}, {"cli", "server"}, {"__main__"}]


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        rel = p.relative_to(PKG.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name.removesuffix(".__init__")] = p
    return out


def _imports() -> dict[str, set[str]]:
    mods = _modules()
    edges = {m: set() for m in mods}
    for m, p in mods.items():
        package = m if p.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                stem = node.module or ""
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    stem = ".".join(base + ([node.module] if node.module else []))
                for a in node.names:
                    target = f"{stem}.{a.name}" if f"{stem}.{a.name}" in mods else stem
                    if target in mods and target != m:
                        edges[m].add(target)
            elif isinstance(node, ast.Import):
                edges[m] |= {a.name for a in node.names if a.name in mods and a.name != m}
    return edges


def _layer(mod: str) -> int:
    part = mod.split(".")[1] if "." in mod else "__init__"
    return next(i for i, s in enumerate(LAYERS) if part in s)


def test_every_module_has_a_layer_and_imports_run_downward():
    edges = _imports()
    up = sorted(f"{a} -> {b}" for a, bs in edges.items() for b in bs if _layer(b) > _layer(a))
    assert up == []


def test_there_is_no_import_circle():
    edges = _imports()
    seen, stack, on, low, idx, circles = {}, [], set(), {}, {}, []

    def visit(v, counter=[0]):
        idx[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in idx:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], idx[w])
        if low[v] == idx[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in edges:
        if v not in idx:
            visit(v)
    del seen
    assert circles == []


def test_physics_reads_no_file():
    """Nothing under physics/ opens a file or calls a reader: the maps come to it as data."""
    for p in (PKG / "physics").glob("*.py"):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        names = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
        calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        assert not {n for n in names if n.startswith("read_")}, p.name
        assert "open" not in calls, p.name


def test_keys_get_set_and_say_what_is_wrong():
    data = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml").model_dump()
    assert keys.get(data, "suspension.rear.spring_n_per_mm") == 500
    assert keys.get(data, "suspension.rear.nope") is keys.MISSING
    keys.put(data, "suspension.rear.spring_n_per_mm", 600.0)
    assert data["suspension"]["rear"]["spring_n_per_mm"] == 600  # a whole-number key stays whole
    with pytest.raises(InputError, match=r"x: no such key in the setup or its car \(keys there: .*spring_n_per_mm"):
        keys.number_at(data, "suspension.rear.sprng_n_per_mm", "x")
    with pytest.raises(InputError, match="not a number"):
        keys.number_at(data, "name", "x")


def test_one_path_validates_every_changed_setup_as_a_file_would_be():
    """set_values, a study's point and a scenario go through analysis/setups: the schema, the checks
    across keys and the element laws, each named."""
    s = ridecalc.load_setup(CONFIGS / "setup2_porpoising.yaml")
    a = ridecalc.set_values(s, {"suspension.rear.spring_n_per_mm": 600})
    b = setups.with_values(s, {"suspension.rear.spring_n_per_mm": 600.0}, s.name, said="set_values at")
    assert a == b
    with pytest.raises(InputError, match=r"set_values at suspension.rear.spring_n_per_mm=-5: .*greater than 0"):
        ridecalc.set_values(s, {"suspension.rear.spring_n_per_mm": -5})
    with pytest.raises(InputError, match=r"--vary at static_ride_height_mm.front=400: .*static_ride_height_mm"):
        setups.with_values(s, {"static_ride_height_mm.front": 400.0})
    full = setups.in_scenario(s, "full_fuel")
    assert full.mass.total_kg == 745 and full.name == f"{s.name} [full_fuel]"
    with pytest.raises(InputError) as exc:
        setups.in_scenario(s, "nope")
    assert str(exc.value).count(s.name) == 1  # the setup named once


def test_a_scenario_the_element_laws_refuse_is_refused_when_its_setup_loads(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(f"car: {CONFIGS / 'setup2_porpoising.yaml'}\nscenarios:\n  silly: {{suspension.rear.spring_n_per_mm: -5}}\n")
    with pytest.raises(InputError) as exc:
        ridecalc.load_setup(p)
    problem = exc.value.problems[0]
    assert problem.startswith(f"{p}:3: scenario silly: suspension.rear.spring_n_per_mm")


def test_the_quasi_static_axle_is_read_by_name():
    from ridecalc.analysis import quasistatic

    assert quasistatic.AxleAt._fields[:2] == ("force", "rate") and "drh_dw" in quasistatic.AxleAt._fields


def test_map_and_check_go_through_the_api():
    r = ridecalc.map_info(CONFIGS / "setup2_porpoising.yaml", points=[(10.0, 30.0)])
    assert r.kind == "map" and any(str(x).startswith("value at") for x in r["item"])
    c = ridecalc.check(CONFIGS / "setup2_porpoising.yaml")
    rows = dict(zip(c["key"], c["value"]))
    assert rows["suspension.rear.spring_n_per_mm"] == 500 and "derived.sprung_mass_kg" in rows
