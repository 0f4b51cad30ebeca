"""The geometry-processing problems from YAML (cases/geometry/): each case runs and gives
what its method must; validate refuses what run refuses."""

from pathlib import Path

import numpy as np
import pytest

import polyfem
from polyfem import CaseError
from polyfem.cases.runner import check_case

CASES = Path(__file__).resolve().parents[2] / "cases" / "geometry"


def test_geodesics_converge_to_the_great_circle_distance(tmp_path):
    r = polyfem.run(CASES / "sphere_geodesics.yaml", outdir=tmp_path)
    assert len(r.levels) == 4 and r.rates("rmse")[-1] > 0.8 and r.levels[-1].errors["rmse"] < 0.03
    assert (tmp_path / "sphere_geodesics_solution.png").is_file()
    lv = r.levels[-1].to_meshio()
    assert {"distance", "exact", "error"} <= set(lv.point_data)


def test_mean_curvature_of_the_sphere(tmp_path):
    r = polyfem.run(CASES / "sphere_curvature.yaml", write=False)
    e = [lv.errors["rmse"] for lv in r.levels]
    assert all(b < a for a, b in zip(e, e[1:])) and e[-1] < 0.01


def test_smoothing_and_editing_write_displacements(tmp_path):
    r = polyfem.run(CASES / "sphere_smoothing.yaml", write=False)
    lv = r.levels[0]
    X = lv.mesh.points
    r0, r1 = np.linalg.norm(X, axis=1), np.linalg.norm(X + lv.u, axis=1)
    assert r1.std() < 0.7 * r0.std()
    r = polyfem.run(CASES / "sphere_editing.yaml", write=False)
    lv = r.levels[0]
    X = lv.mesh.points
    assert np.abs(lv.u[X[:, 2] < -0.5]).max() < 1e-12  # anchors stay
    assert np.allclose(lv.u[X[:, 2] > 0.8], [0, 0, 0.3], atol=1e-12)  # handles move
    assert "displacement" in lv.point_fields()


def test_parameterization_has_no_fold_overs(tmp_path):
    r = polyfem.run(CASES / "cap_parameterization.yaml", outdir=tmp_path)
    assert (tmp_path / "cap_parameterization_solution.png").stat().st_size > 5000  # the checkerboard
    assert all(lv.probes["fold_overs"] == 0 for lv in r.levels)
    uv = r.levels[-1].u
    assert np.allclose(np.linalg.norm(uv[r.levels[-1].mesh.is_boundary_vertex], axis=1), 1)


def test_a_geodesic_cap_and_a_scan_with_holes_are_parameterized(tmp_path, models):
    r = polyfem.run(CASES / "sphere_geodesic_cap.yaml", outdir=tmp_path)
    for lv in r.levels:
        assert lv.probes["fold_overs"] == 0 and len(lv.mesh.boundary_edges) > 0  # a cap: it has a boundary
        assert lv.u.shape == (lv.mesh.n_vertices, 2)  # on the cap, not on the sphere
    bunny = {"problem": "parameterization", "mesh": {"file": str(models / "stanford-bunny.obj")},
             "element": "mean_value", "geometry": {"fill_holes": True}}
    with pytest.warns(UserWarning, match="dropped 1113 vertices"):
        r = polyfem.run(bunny, write=False)
    assert r.levels[0].probes["fold_overs"] == 0 and r.levels[0].mesh.n_faces == 69451 + 143
    bunny["geometry"] = {}
    with pytest.raises(polyfem.MeshError, match="5 loops.*geometry.fill_holes: true"):
        polyfem.run(bunny, write=False)


@pytest.mark.parametrize("case, needle", [
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}}, "geometry.sources: problem geodesics needs it"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "geometry": {"sources": "z > 2"}},
     "geometry.sources: selects no vertex"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "element": "uniform",
      "geometry": {"sources": [0]}}, "uniform has no weak form"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "element": "graph",
      "geometry": {"sources": [0]}}, "needs a gradient"),
    ({"problem": "editing", "mesh": {"generate": "sphere_triangles"}, "geometry": {"anchors": "z < 0", "handles": "z > 0.5"}},
     "geometry.move: problem editing needs it"),
    ({"problem": "curvature", "mesh": {"generate": "sphere_triangles"}, "rhs": "1"}, "rhs does not apply"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"}}, "no boundary"),
    ({"problem": "poisson", "mesh": {"generate": "triangles"}, "exact": "x", "geometry": {"t": 1}}, "geometry does not apply to problem poisson \\(a key of geodesics"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"patch": {"source": 10**6, "radius": 1}}}, "geometry.patch.source: vertex 1000000 is not in the mesh"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"patch": {"source": 0, "radius": 10}}}, "closed surface"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"patch": {"source": 0}}}, "geometry.patch.radius"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "geometry": {"sources": [0], "fill_holes": True}},
     r"geometry.fill_holes does not apply to problem geodesics \(its keys: sources, t, method\)"),
    ({"problem": "curvature", "mesh": {"generate": "sphere_triangles"}, "geometry": {"steps": 2}},
     "geometry.steps does not apply to problem curvature"),
    ({"problem": "editing", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"anchors": "z < 0", "handles": "z > 0.8", "move": [0, 0, 1], "k": 2, "rotations": "arap"}},
     "geometry.rotations is of Laplacian editing; geometry.k"),
    ({"problem": "editing", "mesh": {"generate": "sphere_triangles"}, "element": "uniform",
      "geometry": {"anchors": "z < 0", "handles": "z > 0.8", "move": [0, 0, 1], "k": 2}}, "uniform has no stiffness"),
    ({"problem": "editing", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"anchors": "z < 0", "handles": "z > 0.8", "move": [0, 0, 1], "k": 9}}, "geometry.k"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"},
      "geometry": {"method": "lscm", "boundary": "square", "patch": {"source": 0, "radius": 1}}},
     "geometry.boundary applies to method harmonic"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"}, "element": "mean_value",
      "geometry": {"method": "spectral", "patch": {"source": 0, "radius": 1}}}, "mean_value has no stiffness"),
    ({"problem": "smoothing", "mesh": {"generate": "sphere_triangles"}, "geometry": {"t": 1, "t_unit": "edges"}},
     "geometry.t_unit"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "geometry": {"sources": [0], "method": "lscm"}},
     "geometry.method: 'lscm' is not a method of problem geodesics"),
    ({"problem": "parameterization", "mesh": {"generate": "sphere_triangles"}, "geometry": {"method": "exact"}},
     "geometry.method: 'exact' is not a method of problem parameterization"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_triangles"}, "element": "diamond",
      "geometry": {"sources": [0], "method": "exact"}}, "uses no element"),
    ({"problem": "geodesics", "mesh": {"generate": "sphere_quads"}, "geometry": {"sources": [0], "method": "exact"}},
     "4 corners"),
    ({"problem": "log_map", "mesh": {"generate": "sphere_triangles"}, "geometry": {"sources": "z > 0"}},
     "the log map has one source vertex"),
])
def test_validate_refuses_what_run_refuses(case, needle):
    with pytest.raises(polyfem.PolyfemError, match=needle):
        check_case(case)
    with pytest.raises(polyfem.PolyfemError, match=needle):
        polyfem.run(case, write=False)
    assert issubclass(CaseError, polyfem.PolyfemError)


def test_refined_idt_from_yaml(tmp_path):
    """Geodesics take the refined iDT (distances at the mesh vertices); curvature, which
    needs an operator on the vertices, is refused by run and validate alike."""
    case = {"problem": "geodesics", "mesh": {"generate": "sphere_triangles", "levels": 1, "start_level": 2,
                                             "perturb": 0.3},
            "element": {"name": "idt", "refine": True}, "geometry": {"sources": [0]}}
    r = polyfem.run(case, write=False)
    assert r.levels[0].u.shape == (r.levels[0].mesh.n_vertices,) and r.levels[0].u[0] == 0
    case = {**case, "problem": "curvature", "geometry": {}}
    for call in (check_case, lambda c: polyfem.run(c, write=False)):
        with pytest.raises(polyfem.ElementError, match="mean_curvature: element 'idt' has .* DoFs besides"):
            call(case)


def test_k_harmonic_editing_and_conformal_maps_from_yaml():
    base = {"problem": "editing", "mesh": {"generate": "sphere_triangles", "start_level": 3}, "element": "cotan",
            "geometry": {"anchors": "z < -0.5", "handles": "z > 0.8", "move": [0, 0, 0.3], "k": 2}}
    r = polyfem.run(base, write=False).levels[0]
    X = r.mesh.points
    d = np.asarray(r.u)
    np.testing.assert_allclose(d[X[:, 2] > 0.8] - [0, 0, 0.3], 0, atol=1e-12)
    np.testing.assert_allclose(d[X[:, 2] < -0.5], 0, atol=1e-12)
    assert 0 < d[np.abs(X[:, 2]) < 0.1, 2].mean() < 0.3
    for method in ("lscm", "spectral"):
        case = {"problem": "parameterization", "mesh": {"generate": "sphere_quads", "start_level": 3},
                "element": "diamond", "geometry": {"method": method, "patch": {"source": 0, "radius": 1.2}}}
        p = polyfem.run(case, write=False).levels[0].probes
        assert p["fold_overs"] == 0 and p["conformal_median"] < 1.01
        assert p["log10_area_p99"] - p["log10_area_p1"] > 0.1  # a sphere's cap cannot keep areas


def test_exact_and_point_cloud_geodesics_log_map_and_principal_curvature_from_yaml():
    base = {"problem": "geodesics", "mesh": {"generate": "sphere_triangles", "start_level": 3},
            "geometry": {"sources": [0]}, "exact": "acos(min(max(x * X0 + y * Y0 + z * Z0, -1), 1))"}
    import polyfem.mesh.generate as gen
    X = np.asarray(gen.generate("sphere_triangles", level=3).points)
    base["constants"] = {"X0": float(X[0, 0]), "Y0": float(X[0, 1]), "Z0": float(X[0, 2])}
    errs = {}
    for method in ("heat", "exact", "point_cloud"):
        case = {**base, "geometry": {"sources": [0], "method": method}}
        errs[method] = polyfem.run(case, write=False).levels[0].errors["rmse"]
    assert errs["exact"] < 5e-3 < errs["heat"] < errs["point_cloud"] < 0.2  # 642 vertices
    lm = polyfem.run({"problem": "log_map", "mesh": {"generate": "sphere_quads", "start_level": 3}, "element": "vr",
                      "geometry": {"sources": [0]}}, write=False).levels[0]
    r = np.linalg.norm(lm.u, axis=1)
    assert r[0] == 0 and 2.5 < r.max() < 3.3  # the antipode: π
    k1 = polyfem.run({"problem": "curvature", "mesh": {"generate": "sphere_triangles", "start_level": 3},
                      "geometry": {"kind": "k1"}}, write=False).levels[0]
    assert np.median(np.abs(k1.u - 1)) < 0.01
