"""Boundary conditions on tagged facets and materials on tagged regions
(polyfem.problems.tagged), against scikit-fem on the same Gmsh mesh and tags."""

import numpy as np
import scipy.sparse as sp
import pytest
from gmsh_models import bracket, plate_with_hole

import polyfem
from polyfem.cases.check import check_case
from polyfem.errors import CaseError

E_STEEL, E_RUBBER, NU_STEEL, NU_RUBBER, LOAD = 210.0, 1.0, 0.3, 0.45, (0.0, -0.01)


def _case(path, **over):
    case = {"problem": "elasticity", "mesh": {"file": str(path)}, "element": "p1",
            "material": {"plane": "stress", "regions": {"steel": {"E": E_STEEL, "nu": NU_STEEL},
                                                         "rubber": {"E": E_RUBBER, "nu": NU_RUBBER}}},
            "boundary": {"dirichlet": [{"tag": "clamp", "value": [0, 0]}],
                         "neumann": [{"tag": "load", "value": list(LOAD)}]}}
    case.update(over)
    return case


def _skfem_plate(mesh):
    """The same problem in scikit-fem: P1, plane stress, the materials per triangle, the
    clamp and the traction on the tagged edges."""
    skfem = pytest.importorskip("skfem")
    from skfem.helpers import ddot, div, dot, sym_grad

    tri = mesh.faces.values.reshape(-1, 3)
    m = skfem.MeshTri(mesh.points.T.copy(), tri.T.copy())
    e = skfem.ElementVector(skfem.ElementTriP1())
    basis = skfem.Basis(m, e, intorder=2)
    E = np.where(mesh.cell_tags == 1, E_STEEL, E_RUBBER)
    nu = np.where(mesh.cell_tags == 1, NU_STEEL, NU_RUBBER)
    lam, mu = E * nu / (1 - nu**2), E / (2 * (1 + nu))  # plane stress

    @skfem.BilinearForm
    def a(u, v, w):
        return 2 * w.mu * ddot(sym_grad(u), sym_grad(v)) + w.lam * div(u) * div(v)

    K = skfem.asm(a, basis, lam=lam[:, None] * np.ones((1, basis.X.shape[1])),
                  mu=mu[:, None] * np.ones((1, basis.X.shape[1])))
    # scikit-fem's facets are sorted vertex pairs; ours are mesh.edges
    key = {tuple(sorted(p)): i for i, p in enumerate(m.facets.T.tolist())}
    facet = np.array([key[tuple(sorted(p))] for p in mesh.edges.tolist()])
    clamp, load = facet[mesh.facet_tags == 11], facet[mesh.facet_tags == 12]
    fb = skfem.FacetBasis(m, e, facets=load, intorder=2)

    @skfem.LinearForm
    def traction(v, w):
        return dot(np.array(LOAD)[:, None, None] * np.ones_like(w.x), v)

    b = skfem.asm(traction, fb)
    D = basis.get_dofs(facets=clamp).all()
    u = skfem.solve(*skfem.condense(K, b, D=D))
    return u[basis.nodal_dofs].T  # (n_vertices, 2)


def test_gmsh_plate_with_named_groups_matches_scikit_fem(tmp_path):
    plate_with_hole(tmp_path / "plate.msh", h=0.1)
    mesh = polyfem.read_mesh(tmp_path / "plate.msh")
    r = polyfem.run(_case(tmp_path / "plate.msh"), write=False)
    u = r.levels[0].u
    ref = _skfem_plate(mesh)
    assert np.abs(ref).max() > 1e-3  # the rubber bends: a real load case
    assert np.abs(u - ref).max() < 1e-10 * np.abs(ref).max()
    # the tags carry the regions: the steel cells are far stiffer
    st = r.levels[0].cell_data["von_mises"]
    assert np.isfinite(st).all() and r.material["regions"]["steel"]["E"] == E_STEEL


def test_tags_by_id_and_where_combined_select_the_same_facets(tmp_path):
    plate_with_hole(tmp_path / "plate.msh", h=0.15)
    a = polyfem.run(_case(tmp_path / "plate.msh"), write=False).levels[0].u
    by_id = _case(tmp_path / "plate.msh", boundary={"dirichlet": [{"tag": 11, "value": [0, 0]}],
                                                     "neumann": [{"tag": [12], "value": list(LOAD)}]})
    assert np.allclose(polyfem.run(by_id, write=False).levels[0].u, a)
    # where and tag both hold: the lower half of the clamp only
    half = _case(tmp_path / "plate.msh", boundary={"dirichlet": [{"tag": "clamp", "where": "y < 0.5", "value": [0, 0]}],
                                                    "neumann": [{"tag": "load", "value": list(LOAD)}]})
    b = polyfem.run(half, write=False).levels[0]
    pts = b.mesh.points
    free = (pts[:, 0] < 1e-9) & (pts[:, 1] > 0.55)
    assert np.abs(b.u[free]).max() > 0 and np.abs(b.u[(pts[:, 0] < 1e-9) & (pts[:, 1] < 0.45)]).max() == 0


def test_poisson_on_a_tagged_volume_mesh_reproduces_a_linear_solution(tmp_path):
    """Dirichlet on the clamp and the load faces, the exact flux elsewhere: u = 1 + x + 2y − z
    is reproduced on the bracket's tetrahedra (p1) and with vr."""
    bracket(tmp_path / "b.msh", h=0.3)
    for element in ("p1", "vr"):
        r = polyfem.run({"problem": "poisson", "mesh": {"file": str(tmp_path / "b.msh")}, "element": element,
                         "exact": "1 + x + 2*y - z",
                         "boundary": {"dirichlet": [{"tag": ["clamp", "load"]}]}}, write=False)
        assert r.levels[0].errors["max"] < 1e-10


@pytest.mark.parametrize("change, message", [
    ({"boundary": {"dirichlet": [{"tag": "clamps", "value": [0, 0]}]}},
     r"boundary.dirichlet\[0\].tag: 'clamps' is not a tag name of .*plate.msh \(its boundary tags: clamp \(11\), load \(12\)\)"),
    ({"boundary": {"dirichlet": [{"tag": "steel", "value": [0, 0]}]}},
     r"boundary.dirichlet\[0\].tag: 'steel' is a cell tag of .*plate.msh, not a boundary tag"),
    ({"boundary": {"dirichlet": [{"tag": 99, "value": [0, 0]}]}},
     r"boundary.dirichlet\[0\].tag: no boundary facet has the tag 99 of .*plate.msh"),
    ({"boundary": {"dirichlet": [{"tag": "clamp", "where": "x > 1", "value": [0, 0]}]}},
     r"boundary.dirichlet\[0\]: selects no boundary DoF \(check the condition x > 1 and the tag 'clamp'\)"),
    ({"material": {"regions": {"steel": {"E": 1, "nu": 0.3}}}},
     r"material.regions: 244 cells are in no listed region \(first: cell 223, tag 2\)"),
    ({"material": {"regions": {"iron": {"E": 1, "nu": 0.3}}}},
     r"material.regions.iron.tag: 'iron' is not a tag name of .*plate.msh \(its cell tags: steel \(1\), rubber \(2\)\)"),
])
def test_wrong_tags_are_one_line_errors_in_validate_and_run(tmp_path, change, message):
    plate_with_hole(tmp_path / "plate.msh", h=0.1)
    case = _case(tmp_path / "plate.msh", **change)
    with pytest.raises(polyfem.PolyfemError, match=message):
        polyfem.run(case, write=False)
    with pytest.raises(polyfem.PolyfemError, match=message):
        check_case(case)


def test_regions_need_a_tagged_mesh_and_one_material_for_an_exact_solution(tmp_path):
    case = {"problem": "elasticity", "mesh": {"generate": "triangles"}, "body_force": [0, 1],
            "material": {"regions": {"a": {"E": 1, "nu": 0.3}}}}
    with pytest.raises(CaseError, match=r"material.regions: the mesh has no cell tags"):
        polyfem.run(case, write=False)
    with pytest.raises(polyfem.PolyfemError, match=r"material.regions: an exact solution needs one material"):
        check_case({**case, "exact": ["x", "0"], "body_force": None})


def test_material_regions_on_polyhedra_are_the_submeshes_stiffness():
    """A per-cell material is additive over cells: with μ = λ = 0 on the second region, the
    stiffness is that of the first region's cells alone (vr on Voronoi polyhedra and p1)."""
    from polyfem.assembly import elasticity, elasticity_by_cell
    from polyfem.mesh.generate.families import generate

    for fam, el in (("voronoi_cube", "vr"), ("tets", "p1"), ("voronoi", "vr")):
        m = generate(fam, 1)
        first = np.arange(m.n_cells) < m.n_cells // 2
        K = elasticity_by_cell(m, el, np.where(first, 2.0, 0.0), np.where(first, 0.5, 0.0))
        sub, used = polyfem.Mesh.of_cells(m, np.flatnonzero(first))
        Ks = elasticity(sub, el, lmbda=2.0, mu=0.5)
        d = m.dim
        idx = (used[:, None] * d + np.arange(d)).ravel()
        assert abs(K[idx][:, idx] - Ks).max() < 1e-12 * abs(Ks).max()
        rest = np.setdiff1d(np.arange(K.shape[0]), idx)
        assert abs(K[rest]).max() == 0


def test_a_source_per_region_is_loaded_over_its_cells(tmp_path):
    """rhs per cell tag: the regions' solutions add up to the solution of the sum (and each
    region's load integrates f over its own cells only)."""
    from polyfem.assembly import load_vector

    plate_with_hole(tmp_path / "plate.msh", h=0.15)
    mesh = polyfem.read_mesh(tmp_path / "plate.msh")
    steel = mesh.cell_tags == 1
    b = load_vector(mesh, "vr", lambda p: np.ones(len(p)), cells=steel)
    assert b.sum() == pytest.approx(mesh.face_areas[steel].sum(), rel=1e-12)
    base = {"problem": "poisson", "mesh": {"file": str(tmp_path / "plate.msh")}, "element": "vr",
            "rhs_mode": "consistent", "boundary": {"dirichlet": [{"tag": "clamp"}]}}

    def u(rhs):
        return polyfem.run({**base, "rhs": rhs}, write=False).levels[0].u

    both = u({"steel": "1 + x", "rubber": "2*y"})
    assert np.abs(both).max() > 0
    assert np.allclose(u({"steel": "1 + x"}) + u({2: "2*y"}), both, atol=1e-12)
    el = {"problem": "elasticity", "mesh": {"file": str(tmp_path / "plate.msh")}, "element": "p1",
          "material": {"E": 1, "nu": 0.3}, "boundary": {"dirichlet": [{"tag": "clamp", "value": [0, 0]}]}}
    f = polyfem.run({**el, "body_force": {"steel": [0, -1], "rubber": [1, 0]}}, write=False).levels[0].u
    g = polyfem.run({**el, "body_force": {"steel": [0, -1]}}, write=False).levels[0].u \
        + polyfem.run({**el, "body_force": {"rubber": [1, 0]}}, write=False).levels[0].u
    assert np.allclose(f, g, atol=1e-12) and np.abs(f).max() > 0
    with pytest.raises(polyfem.PolyfemError, match=r"rhs.iron.tag: 'iron' is not a tag name"):
        check_case({**base, "rhs": {"iron": 1}})
    with pytest.raises(polyfem.PolyfemError, match=r"body_force.steel: needs 2 component\(s\), got 3"):
        polyfem.run({**el, "body_force": {"steel": [0, 1, 0]}}, write=False)


@pytest.mark.parametrize("model", ["plate", "bracket"])
def test_a_ranks_rows_with_tags_and_regions_are_the_rows_of_the_whole_mesh(tmp_path, model):
    """solver.method: petsc cuts a tagged mesh into parts that carry their cells' and facets'
    tags: on every part (its cells and halo) the owned rows of the operator with per-region
    materials, the tagged Neumann load and the tagged Dirichlet DoFs are the whole mesh's."""
    from polyfem.assembly import resolve
    from polyfem.mesh.partition import mesh_part, sfc_partition
    from polyfem.problems import Elasticity
    from polyfem.problems.distributed import dof_keys, dof_map

    (plate_with_hole if model == "plate" else bracket)(tmp_path / "m.msh")
    m = polyfem.read_mesh(tmp_path / "m.msh")
    d = m.dim
    problem = Elasticity(E=1.0, nu=0.3, regions={"steel": {"E": 210.0, "nu": 0.3}}, body_force={"rubber": [1.0] * d},
                         dirichlet=[polyfem.problems.BoundaryPart(None, [0] * d, "boundary.dirichlet[0]", "clamp")],
                         neumann=[polyfem.problems.BoundaryPart(None, [0.5] * d, "boundary.neumann[0]", "load")])
    el = resolve(m, "p1")
    layout = el.layout(m)
    K, b, u, fixed, *_ = problem.system(m, el)
    cut = sfc_partition(m, 3)
    for rank in range(3):
        part = mesh_part(m, cut, rank)
        sel = resolve(part.mesh, "p1")
        sub = sel.layout(part.mesh)
        Ks, bs, us, fixed_s, *_ = problem.system(part.mesh, sel, part=True)
        g = dof_map(m, layout, part.mesh, sub, part.gid)
        _, owner = dof_keys(part, sub)
        s = np.flatnonzero(owner == rank)
        rows_s = (s[:, None] * d + np.arange(d)).ravel()
        rows_g = (g[s][:, None] * d + np.arange(d)).ravel()
        cols = np.repeat(g, d) * d + np.tile(np.arange(d), len(g))
        Kr = sp.csr_matrix(Ks)[rows_s].tocoo()
        mapped = sp.csr_matrix((Kr.data, (rows_g[Kr.row], cols[Kr.col])), shape=K.shape)
        assert abs(mapped[rows_g] - sp.csr_matrix(K)[rows_g]).max() <= 1e-12 * abs(K).max()
        assert np.allclose(bs[rows_s], b[rows_g], rtol=1e-12, atol=1e-14 * np.abs(b).max())
        assert np.array_equal(fixed_s[rows_s], fixed[rows_g])
