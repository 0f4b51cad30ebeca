"""The reliability corpus: broken inputs of every kind — mesh files of each format with a
defect, YAML cases with each kind of mistake, command-line misuse. Each must end in a
one-line message and exit code 2 (no traceback), and `validate` must give `run`'s message."""

import pytest

from polyfem.cli import main
from polyfem.mesh.generate import generate, hex_cube
from polyfem.mesh.io import write_mesh

GOOD = "problem: poisson\nmesh: {generate: triangles, n: 2, levels: 1}\nexact: x*y\n"

#: an ASCII VTU of four points (a tetrahedron's corners) and one cell
_VTU = ('<?xml version="1.0"?><VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">'
        '<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1"><Points>'
        '<DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>'
        '<Cells><DataArray type="Int64" Name="connectivity" format="ascii">{conn}</DataArray>'
        '<DataArray type="Int64" Name="offsets" format="ascii">{off}</DataArray>'
        '<DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray>{faces}</Cells>'
        '<CellData>{cells}</CellData></Piece></UnstructuredGrid></VTKFile>')

# (name, case text, files to write {name: text}, needle of the message)
MESH_FILES = [
    ("obj short vertex", "f.obj", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "f.obj:2: a vertex needs 3 coordinates"),
    ("obj bad number", "f.obj", "v 0 0 0\nv 1 0 q\nv 0 1 0\nf 1 2 3\n", "f.obj:2: a vertex coordinate is not a number"),
    ("obj index range", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "f.obj:4: vertex index 4 is out of range"),
    ("obj index zero", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "f.obj:4: vertex index 0"),
    ("obj short face", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "f.obj:4: a face needs at least 3 vertices"),
    ("obj truncated", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4", "f.obj:6:"),
    ("obj bad token", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "f.obj:4: vertex index 'x'"),
    ("obj bad vt index", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n", "texture coordinate index 2"),
    ("obj freeform", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\ncurv 0 1 1 2\nf 1 2 3\n", "unsupported OBJ statement 'curv'"),
    ("obj empty", "f.obj", "", "the file has no faces"),
    ("obj only comments", "f.obj", "# nothing here\n\n", "the file has no faces"),
    ("obj repeated vertex", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n", "repeats a vertex"),
    ("obj zero area", "f.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "zero area"),
    ("obj zero-length edge", "f.obj", "v 0 0 0\nv 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 4\n", "zero-length edge"),
    ("obj overlap", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\n", "overlap"),
    ("obj non-manifold edge", "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
     "non-manifold edge"),
    ("obj non-finite", "f.obj", "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n", "non-finite coordinate"),
    ("off header", "f.off", "OOF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "not an OFF file"),
    ("off counts", "f.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "header announces 4 vertices"),
    ("off short face", "f.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "announces 4 vertices but lists 3"),
    ("off bad number", "f.off", "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "malformed OFF data"),
    ("off index range", "f.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "refers to vertex 7"),
    ("vtu junk", "f.vtu", "<not xml", "f.vtu"),
    ("vtk junk", "f.vtk", "# vtk DataFile Version 2.0\ngarbage\n", "f.vtk"),
    ("msh junk", "f.msh", "$MeshFormat\nbroken\n", "f.msh"),
    ("ovm header", "f.ovm", "NOT OVM\n", "f.ovm"),
    ("ovm truncated", "f.ovm", "OVM ASCII\nVertices\n2\n0 0 0\n", "f.ovm"),
    ("unknown extension", "f.xyz123", "1 2 3", "f.xyz123"),
    ("vtu float tags", "f.vtu", _VTU.format(types="10", conn="0 1 2 3", off="4", faces="",
                                            cells='<DataArray type="Float64" Name="tag" format="ascii">1.5</DataArray>'),
     "f.vtu: cell data 'tag' holds non-integer values (cell 0: 1.5)"),
    ("vtu negative tags", "f.vtu", _VTU.format(types="10", conn="0 1 2 3", off="4", faces="",
                                               cells='<DataArray type="Int64" Name="MaterialIds" format="ascii">-4'
                                                     '</DataArray>'), "has the negative tag -4"),
    ("vtu open polyhedron", "f.vtu", _VTU.format(
        types="42", conn="0 1 2 3", off="4", cells="",
        faces='<DataArray type="Int64" Name="faces" format="ascii">3 3 0 2 1 3 0 1 3 3 0 3 2</DataArray>'
              '<DataArray type="Int64" Name="faceoffsets" format="ascii">13</DataArray>'),
     "cell 0 has 3 faces; a closed polyhedron needs at least 4"),
    ("msh physical point", "f.msh", "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n0 5 \"tip\"\n"
     "3 1 \"body\"\n$EndPhysicalNames\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n2\n"
     "1 15 2 5 1 1\n2 4 2 1 1 1 2 3 4\n$EndElements\n", "physical group tip (id 5) has dimension 0"),
]

CASES = [
    ("unknown key", "problem: poisson\nmesh: {generate: triangles}\nelemnt: p1\n", "did you mean 'element'"),
    ("two unknown keys", "problem: poisson\nmesh: {generate: triangles, levls: 1}\nexakt: x\n", "did you mean 'levels'"),
    ("unknown problem", "problem: poison\nmesh: {generate: triangles}\n", "problem"),
    ("unknown family", "problem: poisson\nmesh: {generate: triangls}\n", "did you mean 'triangles'"),
    ("generator name", "problem: poisson\nmesh: {generate: hex_cube}\n", "family 'hexes'"),
    ("unknown element", "problem: poisson\nmesh: {generate: triangles}\nelement: vrr\nexact: x\n", "vrr"),
    ("unknown element parameter", "problem: poisson\nmesh: {generate: voronoi}\nelement: {name: vr, lamda: 1}\nexact: x\n",
     "lamda"),
    ("bad order", "problem: poisson\nmesh: {generate: voronoi}\nelement: {name: vr, order: 3}\nexact: x\n", "order"),
    ("order 2 aw11", "problem: poisson\nmesh: {generate: voronoi}\nelement: {name: aw11, order: 2}\nexact: x\n", "order"),
    ("p1 on quads", "problem: poisson\nmesh: {generate: quads, levels: 1}\nexact: x\n", "needs a triangle mesh"),
    ("levels zero", "problem: poisson\nmesh: {generate: triangles, levels: 0}\n", "levels"),
    ("negative n", "problem: poisson\nmesh: {generate: triangles, n: -2}\n", "n"),
    ("unknown option", "problem: poisson\nmesh: {generate: triangles, lloyd: 2}\nexact: x\n", "lloyd"),
    ("bad pattern", "problem: poisson\nmesh: {generate: triangles, pattern: zigzag}\nexact: x\n", "pattern"),
    ("file and generate", "problem: poisson\nmesh: {generate: triangles, file: a.obj}\n", "mesh"),
    ("missing file", "problem: poisson\nmesh: {file: missing.obj}\nexact: x\n", "missing.obj"),
    ("euler E", "problem: poisson\nmesh: {generate: quads}\nelement: vr\nexact: 'E*x'\n", "unknown symbol 'E'"),
    ("imaginary I", "problem: poisson\nmesh: {generate: quads}\nelement: vr\nexact: 'x + I'\n", "unknown symbol 'I'"),
    ("bad expression", "problem: poisson\nmesh: {generate: triangles}\nexact: 'x +* y'\n", "exact"),
    ("unknown function", "problem: poisson\nmesh: {generate: triangles}\nexact: 'foo(x)'\n", "foo"),
    ("exact and rhs", "problem: poisson\nmesh: {generate: triangles}\nexact: x\nrhs: '1'\n", "not both"),
    ("elasticity exact scalar", "problem: elasticity\nmesh: {generate: quads}\nelement: vr\nmaterial: {E: 1, nu: 0.3}\n"
     "exact: x\n", "list of components"),
    ("elasticity no material", "problem: elasticity\nmesh: {generate: quads}\nelement: vr\nexact: [x, 0]\n", "material"),
    ("nu too large", "problem: elasticity\nmesh: {generate: quads}\nelement: vr\nmaterial: {E: 1, nu: 0.6}\nexact: [x, 0]\n",
     "nu"),
    ("unknown plane", "problem: elasticity\nmesh: {generate: quads}\nelement: vr\nmaterial: {E: 1, nu: 0.3, plane: flat}\n"
     "exact: [x, 0]\n", "plane"),
    ("plane on 3D", "problem: elasticity\nmesh: {generate: hexes}\nelement: vr\nmaterial: {E: 1, nu: 0.3, plane: stress}\n",
     "applies to 2D meshes"),
    ("components", "problem: elasticity\nmesh: {generate: quads, levels: 1}\nelement: vr\nmaterial: {E: 1, nu: 0.3}\n"
     "exact: [x, 0, 0]\n", "components"),
    ("mixed with linear", "problem: elasticity\nformulation: mixed\nmesh: {generate: quads}\nelement: vr\n"
     "material: {E: 1, nu: 0.3}\nexact: [x, 0]\n", "no order-2 pair"),
    ("bubbles without mixed", "problem: elasticity\nbubbles: true\nmesh: {generate: quads}\nelement: vr\n"
     "material: {E: 1, nu: 0.3}\nexact: [x, 0]\n", "bubbles"),
    ("rhs in elasticity", "problem: elasticity\nmesh: {generate: quads}\nelement: vr\nmaterial: {E: 1, nu: 0.3}\n"
     "rhs: '1'\n", "body_force"),
    ("material in poisson", "problem: poisson\nmesh: {generate: triangles}\nmaterial: {E: 1, nu: 0.3}\nexact: x\n",
     "material does not apply to problem poisson (a key of elasticity"),
    ("eigen with exact", "problem: eigen\nmesh: {generate: sphere_triangles}\nexact: x\n", "does not apply to problem eigen"),
    ("where selects nothing", "problem: poisson\nmesh: {generate: triangles, levels: 1}\nexact: x\n"
     "boundary: {dirichlet: [{where: 'x > 5'}]}\n", "selects no boundary"),
    ("probe outside", "problem: poisson\nmesh: {generate: triangles, levels: 1}\nexact: x\n"
     "probes: [{name: out, at: [2, 2]}]\n", "outside"),
    ("probe pressure", "problem: poisson\nmesh: {generate: triangles, levels: 1}\nexact: x\n"
     "probes: [{name: p, at: [0.5, 0.5], field: pressure}]\n", "pressure"),
    ("sweep key of another problem", GOOD + "sweep: {material.mu: [1, 2]}\n", "material"),
    ("sweep over a misspelt key", GOOD + "sweep: {mesh.levls: [1, 2]}\n", "levls"),
    ("sweep exclude alone", GOOD + "sweep_exclude: [{element: p1}]\n", "sweep_exclude"),
    ("bad solver", GOOD + "solver: {method: lu}\n", "method"),
    ("bad tol", GOOD + "solver: {tol: 2}\n", "tol"),
    ("not a mapping", "- just\n- a list\n", "mapping"),
    ("yaml syntax", "problem: poisson\nmesh: {generate: triangles\n", "yaml"),
    ("two misspelt keys and an element parameter", "problem: poisson\nmesh: {generate: triangles, levls: 2}\n"
     "element: {name: vr, virtual_vertx: area}\nexactt: x\n", "virtual_vertx"),
    ("element, expressions and a where at once", "problem: poisson\nmesh: {generate: triangles}\n"
     "element: {name: vr, virtual_vertx: area}\nexact: 'x*y +'\nboundary: {dirichlet: [{where: 'x <'}]}\n",
     "3 problems"),
    ("tag of a generated mesh", "problem: poisson\nmesh: {generate: triangles, levels: 1}\nexact: x\n"
     "boundary: {dirichlet: [{tag: clamp}]}\n", "boundary.dirichlet[0].tag: 'clamp' is not a tag name"),
    ("tag of the wrong type", "problem: poisson\nmesh: {generate: triangles, levels: 1}\nexact: x\n"
     "boundary: {dirichlet: [{tag: 1.5}]}\n", "tag"),
    ("regions on an untagged mesh", "problem: elasticity\nmesh: {generate: quads, levels: 1}\nelement: vr\n"
     "body_force: [0, 1]\nmaterial: {regions: {steel: {E: 1, nu: 0.3}}}\n", "the mesh has no cell tags"),
    ("region material nu", "problem: elasticity\nmesh: {generate: quads, levels: 1}\nelement: vr\n"
     "body_force: [0, 1]\nmaterial: {regions: {steel: {E: 1, nu: 0.7}}}\n", "nu"),
    ("polyhedral of a planar mesh", "problem: poisson\nmesh: {generate: triangles, polyhedral: {edge_length: 0.1}}\n"
     "exact: x\n", "closed surface"),
    ("closed surface dirichlet", "problem: poisson\nmesh: {generate: sphere_triangles, levels: 1}\nsurface: "
     "'x^2+y^2+z^2-1'\nexact: x\n", "no boundary"),
]


def _error(err: str) -> str:
    """The error of a command's stderr: from its "polyfem: error:" line on (warnings before)."""
    lines = err.strip().splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.startswith("polyfem: error:")), len(lines))
    return "\n".join(lines[first:])


def _same_outcome(capsys, case):
    a = main(["validate", str(case)])
    va = _error(capsys.readouterr().err)
    b = main(["run", str(case), "-q", "-o", str(case.parent / "out")])
    rb = _error(capsys.readouterr().err)
    return a, b, va, rb


@pytest.mark.parametrize("name,fname,text,needle", MESH_FILES, ids=[m[0] for m in MESH_FILES])
def test_broken_mesh_files(tmp_path, capsys, name, fname, text, needle):
    (tmp_path / fname).write_text(text)
    assert main(["info", str(tmp_path / fname)]) == 2
    err = capsys.readouterr().err
    errors = [ln for ln in err.splitlines() if ln.startswith("polyfem: error:")]
    assert len(errors) == 1 and needle.lower() in errors[0].lower() and "Traceback" not in err, err
    case = tmp_path / "case.yaml"
    case.write_text(f"problem: poisson\nmesh: {{file: {fname}}}\nelement: vr\nexact: x\n")
    a, b, va, rb = _same_outcome(capsys, case)
    assert a == b == 2 and va == rb and needle.lower() in rb.lower(), (va, rb)


@pytest.mark.parametrize("name,text,needle", CASES, ids=[c[0] for c in CASES])
def test_broken_cases(tmp_path, capsys, name, text, needle):
    case = tmp_path / "case.yaml"
    case.write_text(text)
    a, b, va, rb = _same_outcome(capsys, case)
    assert a == 2 and b == 2, (name, va, rb)
    assert needle.lower() in rb.lower() and va == rb, (name, va, rb)


@pytest.mark.parametrize("argv,needle", [
    (["run"], "the following arguments are required"),
    (["frobnicate"], "invalid choice"),
    (["run", "case.yaml", "--set", "nokey"], "expected KEY=VALUE"),
    (["run", "case.yaml", "--set", "mesh.n=[1,"], "not valid YAML"),
    (["run", "case.yaml", "--set", "mesh.levls=2"], "levls"),
    (["info"], "the following arguments are required"),
])
def test_command_line_misuse(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.yaml").write_text(GOOD)
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's usage errors
        code = e.code
    assert code == 2 and needle in capsys.readouterr().err


def test_the_corpus_is_large():
    assert len(MESH_FILES) + len(CASES) + 6 >= 60


def test_volume_files_with_defects(tmp_path, capsys):
    """A volume mesh whose cell is not closed, and elasticity with aw11 on a volume file."""
    write_mesh(tmp_path / "cube.vtu", hex_cube(2))
    case = tmp_path / "case.yaml"
    case.write_text("problem: poisson\nmesh: {file: cube.vtu}\nelement: aw11\nexact: x\n")
    a, b, va, rb = _same_outcome(capsys, case)
    assert a == b == 2 and va == rb and "aw11" in rb
    write_mesh(tmp_path / "s.obj", generate("sphere_triangles", 0))
    case.write_text("problem: elasticity\nmesh: {file: s.obj}\nelement: vr\nmaterial: {E: 1, nu: 0.3}\n"
                    "boundary: {dirichlet: none, constraint: mean}\nbody_force: [x, 0, 0]\n")
    a, b, va, rb = _same_outcome(capsys, case)
    assert a == b == 2 and va == rb and "surface" in rb


def test_all_static_problems_are_reported_at_once(tmp_path, capsys):
    """Schema errors and the element's parameters in one message; then the element, every
    expression and every boundary condition in one message, each with its key path."""
    case = tmp_path / "case.yaml"
    case.write_text("problem: poisson\nmesh: {generate: triangles, levls: 2}\nelement: {name: vr, virtual_vertx: area}\n"
                    "exactt: x\nsolver: {method: cholmodd}\n")
    assert main(["validate", str(case)]) == 2
    err = _error(capsys.readouterr().err)
    for needle in ("mesh.levls: unknown key", "exactt: unknown key", "solver.method: must be",
                   "element: element 'vr' has no parameter 'virtual_vertx'"):
        assert needle in err, err
    case.write_text("problem: elasticity\nmesh: {generate: triangles}\nelement: {name: vr, virtual_vertx: area}\n"
                    "material: {E: 1, nu: 0.3}\nexact: ['x +', 'y']\nboundary: {dirichlet: [{where: 'x <'}], "
                    "neumann: [{where: 'x > 0.9', value: ['nx *', 0]}]}\n")
    assert main(["validate", str(case)]) == 2
    err = _error(capsys.readouterr().err)
    assert "4 problems:" in err
    for needle in ("element: element 'vr'", "exact[0]: cannot parse", "boundary.dirichlet[0].where: cannot parse",
                   "boundary.neumann[0].value: cannot parse"):
        assert needle in err, err


def test_problems_of_several_levels_are_reported_at_once(tmp_path, capsys):
    """validate goes on after a level's problem: a condition that selects nothing on the
    first file and a broken second file, in one message (run stops at the first)."""
    write_mesh(tmp_path / "good.obj", generate("irregular_triangles", 1))
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    case = tmp_path / "case.yaml"
    case.write_text("problem: poisson\nmesh: {files: [good.obj, bad.obj]}\nelement: p1\nexact: x*y\n"
                    "boundary: {dirichlet: [{where: 'x < -1'}]}\n")
    assert main(["validate", str(case)]) == 2
    err = _error(capsys.readouterr().err)
    assert "2 problems:" in err and "good: boundary.dirichlet[0]: selects no boundary DoF" in err
    assert "bad.obj:3: vertex index 9 is out of range" in err
    assert main(["run", str(case), "-q", "-o", str(tmp_path / "out")]) == 2
    assert "selects no boundary DoF" in _error(capsys.readouterr().err)
