"""The package's layering: imports point one way (mesh -> elements -> assembly -> problems
-> cases -> report/cli), no import cycles, no private names imported across modules, no
function-local imports of polyfem modules (they would hide a cycle)."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "polyfem"

# lower layers first; a module may import its own layer and the layers below
LAYERS = [
    ["polyfem.errors", "polyfem.suggest", "polyfem.text", "polyfem.lazy", "polyfem.memory", "polyfem.sorting", "polyfem.spill"],
    ["polyfem.mesh"],
    ["polyfem.sparse", "polyfem.krylov", "polyfem.halves"],
    ["polyfem.elements"],
    ["polyfem.assembly", "polyfem.solvers", "polyfem.expressions", "polyfem.expression_parser", "polyfem.mixed"],
    ["polyfem.problems"],
    ["polyfem.results", "polyfem.geometry"],
    ["polyfem.cases"],
    ["polyfem.report", "polyfem.benchmarks", "polyfem.editor"],
    ["polyfem.cli", "polyfem.commands", "polyfem.__main__", "polyfem"],
]


def room(module: str, rooms: list[list[str]]) -> int:
    """The index of the room (a list of module prefixes) that holds ``module``: the longest
    prefix wins."""
    best = None
    for i, names in enumerate(rooms):
        for n in names:
            if (module == n or module.startswith(n + ".")) and (best is None or len(n) > best[1]):
                best = (i, len(n))
    assert best is not None, f"{module} is in no room"
    return best[0]


def layer(module: str) -> int:
    return room(module, LAYERS)


def modules():
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        yield name, p


#: the calls that load a module by name later (polyfem.lazy, importlib)
LOADERS = ("import_module", "lazy_module")


def imports(path: Path, name: str):
    """(imported module, names, line, top level?) of every polyfem import in a file."""
    tree = ast.parse(path.read_text())
    top = set(id(n) for n in tree.body)
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            mod = node.module
            if node.level:  # relative
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                mod = ".".join(base[: len(base) - node.level + 1] + [mod])
            if mod.split(".")[0] == "polyfem":
                yield mod, [a.name for a in node.names], node.lineno, id(node) in top
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "polyfem":
                    yield a.name, [], node.lineno, id(node) in top
        elif isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) in LOADERS \
                and node.args and isinstance(node.args[0], ast.Constant) and str(node.args[0].value).startswith("polyfem"):
            # a module loaded when first used (start-up time) is an import all the same: it
            # must point down and must not close a cycle
            yield node.args[0].value, [], node.lineno, True


ALL = dict(modules())


def _target(mod: str, names: list[str]) -> list[str]:
    """`from polyfem.x import y`: y may itself be a submodule."""
    out = [mod]
    for n in names:
        if f"{mod}.{n}" in ALL:
            out.append(f"{mod}.{n}")
    return out


@pytest.mark.parametrize("name", sorted(ALL))
def test_imports_point_down_and_are_public(name):
    for mod, names, line, top in imports(ALL[name], name):
        where = f"{ALL[name].relative_to(PKG.parent)}:{line}"
        if name != "polyfem":  # the package's run() defers the case machinery (load time)
            assert top, f"{where}: function-local import of {mod}"
        for target in _target(mod, names):
            if target == "polyfem":
                continue
            assert layer(target) <= layer(name), f"{where}: {name} (layer {layer(name)}) imports {target} (layer {layer(target)})"
        private = [n for n in names if n.startswith("_") and n != "__version__"]
        assert not private, f"{where}: imports private {private} from {mod}"


def test_no_import_cycles():
    graph = {name: set() for name in ALL}
    for name, path in ALL.items():
        for mod, names, _, top in imports(path, name):
            if top:
                graph[name].update(t for t in _target(mod, names) if t in ALL and t != name)
    state = {}

    def visit(n, stack):
        state[n] = 1
        for m in graph[n]:
            if state.get(m) == 1 and not (n.startswith(m + ".") and ALL[m].name == "__init__.py"):
                raise AssertionError("import cycle: " + " -> ".join(stack + [n, m]))
            if m not in state:
                visit(m, stack + [n])
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [])


def test_tables_do_not_load_the_case_runner():
    code = "import sys, polyfem.report.tables; print('polyfem.cases.runner' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


def _code(text: str) -> str:
    """The text without its docstrings (their examples name families and problems as a user
    would)."""
    lines = text.splitlines()
    for node in ast.walk(ast.parse(text)):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                and isinstance(getattr(body[0], "value", None), ast.Constant) and isinstance(body[0].value.value, str):
            for i in range(body[0].lineno - 1, body[0].end_lineno):
                lines[i] = ""
    return "\n".join(lines)


def test_the_assembler_names_no_family_and_no_mesh_kind_route():
    text = _code("\n".join(p.read_text() for p in sorted((PKG / "assembly").glob("*.py"))))
    for family in ("vr", "diamond", "harmonic", "aw11", "degoes20", "Polyhedron", "Polygon"):
        assert f"'{family}'" not in text and f'"{family}"' not in text and family + "(" not in text
    # the only test of the mesh kind: elasticity is not defined on surfaces (a fact of the problem)
    assert re.findall(r"mesh\.kind\s*(?:==|!=|not in|in)\s*[\w.\"']+", text) == ['mesh.kind == "surface"']


GEOMETRY = {"batches", "forms", "params", "quadrature", "simplex", "lagrange", "polygon", "trace", "virtual_vertex", "facets",
            "polyhedron", "harmonic_basis", "quadratic_refinement",
            "threads", "sampling", "idt_refine"}


@pytest.mark.parametrize("name", sorted(n for n in ALL if n.startswith("polyfem.elements.")))
def test_element_geometry_imports_no_family(name):
    """Shared geometry imports only other geometry (never the interface or a family); a
    family imports the interface and geometry, never another family."""
    short = name.rsplit(".", 1)[1]
    for mod, names, line, _ in imports(ALL[name], name):
        for target in _target(mod, names):
            if not target.startswith("polyfem.elements.") or target == name:
                continue
            other = target.rsplit(".", 1)[1]
            if short in GEOMETRY:
                assert other in GEOMETRY, f"{name}:{line} (geometry) imports {target}"
            else:
                assert other in GEOMETRY or other == "base", f"{name}:{line} (family) imports {target}"


def test_nothing_in_the_package_imports_the_benchmarks():
    for name, path in ALL.items():
        if name.startswith("polyfem.benchmarks"):
            continue
        for mod, names, line, _ in imports(path, name):
            assert not any(t.startswith("polyfem.benchmarks") for t in _target(mod, names)), f"{name}:{line}"


# the rooms of polyfem.cases, lower first: a module imports its own room and the rooms below
CASES_ROOMS = [
    ["polyfem.cases.paths", "polyfem.cases.sweep", "polyfem.cases.yaml_text", "polyfem.cases.executors"],
    ["polyfem.cases.specs"],
    ["polyfem.cases.problem_types"],
    ["polyfem.cases.schema", "polyfem.cases.budget"],
    ["polyfem.cases.load"],
    ["polyfem.cases.levels"],
    ["polyfem.cases.check", "polyfem.cases.runner"],
    ["polyfem.cases"],
]


def _cases_room(module: str) -> int:
    return room(module, CASES_ROOMS)


@pytest.mark.parametrize("name", sorted(n for n in ALL if n.startswith("polyfem.cases")))
def test_case_stages_import_downwards(name):
    """schema ← load ← levels ← check / runner; the problem types see only the shared
    schema pieces (specs), never the stages that call them."""
    for mod, names, line, _ in imports(ALL[name], name):
        for target in _target(mod, names):
            if target.startswith("polyfem.cases") and target != "polyfem.cases":
                assert _cases_room(target) <= _cases_room(name), f"{name}:{line} imports {target}"


STAGES = ["schema", "load", "check", "levels", "runner", "budget"]


@pytest.mark.parametrize("stage", STAGES)
def test_case_stages_name_no_problem(stage):
    """The stages reach a problem only through its problem type: no problem's name in a
    string, no problem class, no geometry function (adding a problem type edits no stage)."""
    path = PKG / "cases" / f"{stage}.py"
    text = _code(path.read_text())
    for problem in ("poisson", "elasticity", "eigen", "geodesics", "curvature", "smoothing", "editing",
                    "parameterization"):
        assert f'"{problem}"' not in text and f"'{problem}'" not in text, f"{stage}.py names {problem!r}"
    for mod, names, line, _ in imports(path, f"polyfem.cases.{stage}"):
        for target in _target(mod, names):
            assert not target.startswith("polyfem.geometry"), f"{stage}.py:{line} imports {target}"
            assert not target.startswith("polyfem.problems") or target == "polyfem.problems.distributed" \
                or (target == "polyfem.problems" and names == ["distributed"]), f"{stage}.py:{line} imports {target}"


def test_every_registered_problem_type_lives_in_its_room():
    from polyfem.cases.problem_types import problem_types

    for name, ptype in problem_types().items():
        assert type(ptype).__module__.startswith("polyfem.cases.problem_types."), name


# the rooms of polyfem.assembly, lower first
ASSEMBLY_ROOMS = [["polyfem.assembly.material"], ["polyfem.assembly.operators"],
                  ["polyfem.assembly.probes", "polyfem.assembly.norms"], ["polyfem.assembly"]]


@pytest.mark.parametrize("name", sorted(n for n in ALL if n.startswith("polyfem.assembly")))
def test_assembly_rooms_import_downwards(name):
    """The Lamé law needs no operator; probes and norms use the operators, never each other."""
    room = next(i for i, names in enumerate(ASSEMBLY_ROOMS) if name in names)
    for mod, names, line, _ in imports(ALL[name], name):
        for target in _target(mod, names):
            if target.startswith("polyfem.assembly") and target != name:
                there = next(i for i, ns in enumerate(ASSEMBLY_ROOMS) if target in ns)
                assert there < room or target == "polyfem.assembly" and name == "polyfem.assembly", \
                    f"{name}:{line} imports {target}"


MESH_PARTS = ["polyfem.mesh.validation", "polyfem.mesh.topology", "polyfem.mesh.geometry"]


@pytest.mark.parametrize("name", MESH_PARTS)
def test_mesh_parts_import_only_the_cell_vocabulary(name):
    """The Mesh class is assembled from validation, topology and geometry; each of them
    imports the shared cell vocabulary (mesh.cells) and lower helpers, never another part
    or the Mesh class."""
    for mod, names, line, _ in imports(ALL[name], name):
        for target in _target(mod, names):
            assert target not in MESH_PARTS + ["polyfem.mesh.mesh"], f"{name}:{line} imports {target}"
