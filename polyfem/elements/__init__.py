"""Element families behind one interface (:mod:`polyfem.elements.base`).

One class per (method, mesh kind), registered under the method's user-facing name; a name
picks its class by the mesh kind. The classes can also be used directly::

    polyfem.stiffness(mesh, polyfem.elements.AW11(lam=0.5))

The table of the registered names, their classes per mesh kind and their papers is made from
the registry: ``polyfem list classes`` (:mod:`polyfem.report.catalog`; docs/methods.md).

graph, belkin, tufted and idt are Laplace–Beltrami discretizations of geometry processing
(stiffness and mass, no gradient); :func:`point_cloud_laplacian` needs no mesh.
"""

from polyfem.elements.base import (BUILTIN_FAMILIES, MESH_KINDS, OPERATORS, REGISTRY, AssembledElement, DofLayout,
                                   Element, ElementSpec, Param, available_elements, element_classes, get_element,
                                   kinds_of, load_families, register)
from polyfem.elements.batches import BlockBatch, DiagonalBatch, FacetBatch, GradientBatch, ValueBatch
from polyfem.lazy import lazy_names

# the families' classes load with their module, when a name is first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "aw11": ["AW11"], "belkin": ["BelkinLaplacian"], "degoes20": ["DeGoes20"],
    "diamond_polygon": ["DiamondPolygon"], "diamond_polyhedron": ["DiamondPolyhedron"], "graph": ["GraphLaplacian"],
    "harmonic_polygon": ["HarmonicPolygon"], "harmonic_polyhedron": ["HarmonicPolyhedron"],
    "idt": ["IntrinsicDelaunayLaplacian"], "p1": ["P1Tetrahedra", "P1Triangles"], "p2": ["P2Tetrahedra", "P2Triangles"],
    "tufted": ["TuftedLaplacian", "point_cloud_laplacian", "tufted_laplacian"],
    "vr2_polygon": ["QuadraticVirtualRefinementPolygon"], "vr2_polyhedron": ["QuadraticVirtualRefinementPolyhedron"],
    "vr_polygon": ["VirtualRefinementPolygon"], "vr_polyhedron": ["VirtualRefinementPolyhedron"],
})

__all__ = [
    "AW11", "BelkinLaplacian", "GraphLaplacian", "IntrinsicDelaunayLaplacian", "TuftedLaplacian", "point_cloud_laplacian", "tufted_laplacian", "DeGoes20", "DiamondPolygon", "DiamondPolyhedron", "HarmonicPolygon", "HarmonicPolyhedron",
    "P1Tetrahedra", "P1Triangles", "P2Tetrahedra", "P2Triangles", "VirtualRefinementPolygon", "VirtualRefinementPolyhedron", "QuadraticVirtualRefinementPolygon", "QuadraticVirtualRefinementPolyhedron",
    "AssembledElement", "DofLayout", "Element", "ElementSpec", "Param", "REGISTRY", "MESH_KINDS", "OPERATORS",
    "BlockBatch", "DiagonalBatch", "FacetBatch", "GradientBatch", "ValueBatch",
    "available_elements", "element_classes", "get_element", "kinds_of", "load_families", "register", "BUILTIN_FAMILIES",
]
