import numpy as np
import pytest

import polyfem
from polyfem import ElementError
from polyfem.elements.base import REGISTRY, Element, Param, register
from polyfem.elements.batches import BlockBatch, DiagonalBatch, GradientBatch, ValueBatch
from polyfem.mesh.generate import quad_square, tet_cube, triangle_sphere, triangle_square


def test_unknown_element_lists_what_is_available():
    with pytest.raises(ElementError, match=r"unknown element 'P1'; did you mean 'p1'.*available: .*p1"):
        polyfem.stiffness(triangle_square(2), "P1")


def test_unknown_parameter_is_named():
    with pytest.raises(ElementError, match=r"element 'p1' has no parameter 'lam' \(its parameters: none\)"):
        polyfem.stiffness(triangle_square(2), "p1", lam=1.0)
    # a parameter of the volume class only, on polygons: the refusing class's kinds are named
    with pytest.raises(ElementError, match=r"element 'harmonic' on planar, surface meshes has no parameter "
                                           r"'cell_offset'; did you mean 'offset'\?"):
        polyfem.stiffness(quad_square(2), "harmonic", cell_offset=0.3)


@pytest.fixture
def stiffness_only_element():
    @register
    class Lumpy(Element):
        """A test family: one vertex-based stiffness block per polygon, no gradients."""

        name = "_test_lumpy"
        kinds = ("planar",)
        operators = ("stiffness", "mass")
        parameters = {"scale": Param(float, 1.0, "scale", yaml="factor")}

        def local_stiffness(self, mesh):
            return [BlockBatch(block, rows, np.broadcast_to(self.params["scale"] * (np.eye(k) - 1.0 / k), (len(rows), k, k)))
                    for k, (rows, block) in mesh.faces.groups().items()]

        def local_mass(self, mesh):
            return [BlockBatch(block, rows, np.broadcast_to(np.eye(k) / k, (len(rows), k, k)))
                    for k, (rows, block) in mesh.faces.groups().items()]

    yield Lumpy
    del REGISTRY["_test_lumpy"]


def test_a_new_family_plugs_in_without_touching_the_assembler(stiffness_only_element):
    m = quad_square(3)
    K = polyfem.stiffness(m, "_test_lumpy", scale=2.0)
    assert abs(K @ np.ones(m.n_vertices)).max() < 1e-14
    assert abs(K - K.T).max() == 0
    assert polyfem.mass(m, "_test_lumpy", lumped=True).diagonal().sum() == pytest.approx(m.n_faces)
    with pytest.raises(ElementError, match=r"provides stiffness, mass but not gradient"):
        polyfem.gradient(m, "_test_lumpy")
    with pytest.raises(ElementError, match=r"does not support volume meshes"):
        polyfem.stiffness(tet_cube(1), "_test_lumpy")
    with pytest.raises(ElementError, match="scale must be a number"):
        polyfem.stiffness(m, "_test_lumpy", scale="big")


def test_surface_elasticity_is_refused():
    with pytest.raises(ElementError, match="not on surfaces"):
        polyfem.elasticity(triangle_sphere(1), "p1", E=1, nu=0.3)


@pytest.mark.parametrize("kw, match", [({"E": 1}, "needs E and nu"), ({"E": -1, "nu": 0.3}, "must be positive"),
                                       ({"E": 1, "nu": 0.5}, r"\(-1, 0.5\)"), ({"E": 1, "nu": 0.3, "mu": 1}, "either")])
def test_bad_material(kw, match):
    with pytest.raises(ElementError, match=match):
        polyfem.elasticity(triangle_square(1), "p1", **kw)


def test_lame_parameters():
    lam, mu = polyfem.lame_parameters(E=1.0, nu=0.25)
    assert lam == pytest.approx(0.4) and mu == pytest.approx(0.4)


def test_batches_are_cached_per_mesh():
    m = triangle_square(3)
    el = polyfem.get_element("p1", m)
    assert el.gradient_batches(m) is el.gradient_batches(m)
    assert el.value_batches(m) is polyfem.get_element("p1", m).value_batches(m)  # per class and parameters
    assert polyfem.dof_positions(m, "p1") is m.points


def test_a_name_picks_its_class_by_mesh_kind():
    from polyfem import elements as E

    assert type(polyfem.get_element("vr", quad_square(2))) is E.VirtualRefinementPolygon
    assert type(polyfem.get_element("vr", tet_cube(1))) is E.VirtualRefinementPolyhedron
    assert type(polyfem.get_element("p1", triangle_sphere(0))) is E.P1Triangles
    assert type(polyfem.get_element("p1", tet_cube(1))) is E.P1Tetrahedra
    assert polyfem.elements.kinds_of("aw11") == ["planar", "surface"]
    m = quad_square(3)
    assert abs(polyfem.stiffness(m, E.AW11(lam=0.5)) - polyfem.stiffness(m, "aw11", lam=0.5)).max() == 0
    assert abs(polyfem.stiffness(m, E.VirtualRefinementPolygon) - polyfem.stiffness(m, "vr")).max() == 0
    with pytest.raises(ElementError, match=r"VirtualRefinementPolygon \('vr'\) handles planar, surface meshes, "
                                           r"not volume ones; use VirtualRefinementPolyhedron or the name 'vr'"):
        polyfem.stiffness(tet_cube(1), E.VirtualRefinementPolygon())
    with pytest.raises(ElementError, match=r"AW11 \('aw11'\) handles planar, surface meshes, not volume ones "
                                           r"\(element 'aw11' supports: planar, surface\)"):
        polyfem.stiffness(tet_cube(1), E.AW11())


def test_a_spec_checks_parameters_against_every_class_of_the_name():
    spec = polyfem.get_element("harmonic", quadrature="area_fan")  # valid on polygons
    assert spec.name == "harmonic" and spec.params == {"quadrature": "area_fan"}
    assert "cell_offset" in spec.parameters and "quadrature" in spec.parameters
    with pytest.raises(ElementError, match="area_fan is a polygon quadrature"):
        spec.on(tet_cube(1))
    with pytest.raises(ElementError, match="has no parameter 'lamda'; did you mean 'lam'"):
        polyfem.get_element("aw11", lamda=1)
    with pytest.raises(ElementError, match=r"virtual_vertex must be one of \['area'\], got 'trace'"):
        polyfem.stiffness(tet_cube(1), "diamond", virtual_vertex="trace")


@pytest.mark.parametrize("make, match", [
    (lambda: BlockBatch(np.zeros((4, 3), int), np.arange(4), np.zeros((4, 3, 4))), r"BlockBatch: blocks has shape \(4, 3, 4\), expected \(4, 3, 3\)"),
    (lambda: BlockBatch(np.zeros((4, 3), int), np.arange(5), np.zeros((4, 3, 3))), r"cells has shape \(5,\), expected \(4\)"),
    (lambda: DiagonalBatch(np.zeros((4, 3), int), np.arange(4), np.zeros((4, 3, 3))), r"DiagonalBatch: diagonal has shape \(4, 3, 3\)"),
    (lambda: GradientBatch(np.zeros((4, 3), int), np.arange(4), grad=np.zeros((4, 1, 2, 3)), weights=np.zeros((4, 2))),
     r"GradientBatch: weights has shape \(4, 2\), expected \(4, 1\)"),
    (lambda: ValueBatch(np.zeros((4, 3), int), np.arange(4), values=np.zeros((4, 6, 3)), weights=np.zeros((4, 6)),
                        points=np.zeros((4, 5, 2))), r"ValueBatch: points has shape \(4, 5, 2\), expected \(4, 6, ·\)"),
])
def test_batch_shapes_are_checked_at_construction(make, match):
    with pytest.raises(ElementError, match=match):
        make()
