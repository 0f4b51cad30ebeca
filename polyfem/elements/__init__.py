"""Element families behind one interface (:mod:`polyfem.elements.base`).

One class per (method, mesh kind), registered under the method's user-facing name; a name
picks its class by the mesh kind. The classes can also be used directly::

    polyfem.stiffness(mesh, polyfem.elements.AW11(lam=0.5))

The table of the registered names, their classes per mesh kind and their papers is made from
the registry: ``polyfem list classes`` (:mod:`polyfem.report.catalog`; docs/methods.md).

graph, belkin, tufted and idt are Laplace–Beltrami discretizations of geometry processing
(stiffness and mass, no gradient); :func:`point_cloud_laplacian` needs no mesh.
"""

from polyfem.elements.aw11 import AW11
from polyfem.elements.belkin import BelkinLaplacian
from polyfem.elements.base import (MESH_KINDS, OPERATORS, REGISTRY, AssembledElement, DofLayout, Element, ElementSpec,
                                   Param, available_elements, element_classes, get_element, kinds_of, register)
from polyfem.elements.batches import BlockBatch, DiagonalBatch, FacetBatch, GradientBatch, ValueBatch
from polyfem.elements.degoes20 import DeGoes20
from polyfem.elements.diamond_polygon import DiamondPolygon
from polyfem.elements.diamond_polyhedron import DiamondPolyhedron
from polyfem.elements.graph import GraphLaplacian
from polyfem.elements.harmonic_polygon import HarmonicPolygon
from polyfem.elements.harmonic_polyhedron import HarmonicPolyhedron
from polyfem.elements.idt import IntrinsicDelaunayLaplacian
from polyfem.elements.p1 import P1Tetrahedra, P1Triangles
from polyfem.elements.p2 import P2Tetrahedra, P2Triangles
from polyfem.elements.tufted import TuftedLaplacian, point_cloud_laplacian, tufted_laplacian
from polyfem.elements.vr2_polygon import QuadraticVirtualRefinementPolygon
from polyfem.elements.vr2_polyhedron import QuadraticVirtualRefinementPolyhedron
from polyfem.elements.vr_polygon import VirtualRefinementPolygon
from polyfem.elements.vr_polyhedron import VirtualRefinementPolyhedron

__all__ = [
    "AW11", "BelkinLaplacian", "GraphLaplacian", "IntrinsicDelaunayLaplacian", "TuftedLaplacian", "point_cloud_laplacian", "tufted_laplacian", "DeGoes20", "DiamondPolygon", "DiamondPolyhedron", "HarmonicPolygon", "HarmonicPolyhedron",
    "P1Tetrahedra", "P1Triangles", "P2Tetrahedra", "P2Triangles", "VirtualRefinementPolygon", "VirtualRefinementPolyhedron", "QuadraticVirtualRefinementPolygon", "QuadraticVirtualRefinementPolyhedron",
    "AssembledElement", "DofLayout", "Element", "ElementSpec", "Param", "REGISTRY", "MESH_KINDS", "OPERATORS",
    "BlockBatch", "DiagonalBatch", "FacetBatch", "GradientBatch", "ValueBatch",
    "available_elements", "element_classes", "get_element", "kinds_of", "register",
]
