"""Gmsh models with physical groups, made with the gmsh Python package (the test extra)."""

from __future__ import annotations

import pytest


def plate_with_hole(path, h: float = 0.1, version: float = 4.1, binary: bool = False) -> None:
    """A plate [0, 2] x [0, 1] with a hole of radius 0.2 at (0.5, 0.5), as two surfaces
    split at x = 1: physical surfaces ``steel`` (1, the left, with the hole) and ``rubber``
    (2), physical curves ``clamp`` (11, x = 0) and ``load`` (12, x = 2)."""
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.add("plate")
        occ = gmsh.model.occ
        a = occ.addRectangle(0, 0, 0, 1, 1)
        cut, _ = occ.cut([(2, a)], [(2, occ.addDisk(0.5, 0.5, 0, 0.2, 0.2))])
        occ.fragment(cut, [(2, occ.addRectangle(1, 0, 0, 1, 1))])
        occ.synchronize()

        def box(d, t):
            return gmsh.model.getBoundingBox(d, t)

        surfs = [t for _, t in gmsh.model.getEntities(2)]
        left = [t for t in surfs if box(2, t)[3] < 1 + 1e-6]
        curves = [t for _, t in gmsh.model.getEntities(1)]
        gmsh.model.addPhysicalGroup(1, [t for t in curves if box(1, t)[3] < 1e-6], 11, name="clamp")
        gmsh.model.addPhysicalGroup(1, [t for t in curves if box(1, t)[0] > 2 - 1e-6], 12, name="load")
        gmsh.model.addPhysicalGroup(2, left, 1, name="steel")
        gmsh.model.addPhysicalGroup(2, [t for t in surfs if t not in left], 2, name="rubber")
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.Binary", int(binary))
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def bracket(path, h: float = 0.25, point_group: bool = False, line_group: bool = False) -> None:
    """An L-bracket ([0, 2] x [0, 1] x [0, 1] minus [1, 2] x [0, 1] x [0.5, 1]) of
    tetrahedra, as two volumes split at x = 1: physical volumes ``steel`` (1, x < 1) and
    ``rubber`` (2), physical surfaces ``clamp`` (11, x = 0) and ``load`` (12, x = 2).
    ``point_group``/``line_group`` add a physical group of dimension 0/1 (``tip``)."""
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.add("bracket")
        occ = gmsh.model.occ
        occ.fragment([(3, occ.addBox(0, 0, 0, 1, 1, 1))], [(3, occ.addBox(1, 0, 0, 1, 1, 0.5))])
        occ.synchronize()

        def box(d, t):
            return gmsh.model.getBoundingBox(d, t)

        vols = [t for _, t in gmsh.model.getEntities(3)]
        left = [t for t in vols if box(3, t)[3] < 1 + 1e-6]
        surfs = [t for _, t in gmsh.model.getEntities(2)]
        gmsh.model.addPhysicalGroup(2, [t for t in surfs if box(2, t)[3] < 1e-6], 11, name="clamp")
        gmsh.model.addPhysicalGroup(2, [t for t in surfs if box(2, t)[0] > 2 - 1e-6], 12, name="load")
        gmsh.model.addPhysicalGroup(3, left, 1, name="steel")
        gmsh.model.addPhysicalGroup(3, [t for t in vols if t not in left], 2, name="rubber")
        if point_group:
            gmsh.model.addPhysicalGroup(0, [gmsh.model.getEntities(0)[0][1]], 21, name="tip")
        if line_group:
            gmsh.model.addPhysicalGroup(1, [gmsh.model.getEntities(1)[0][1]], 22, name="tip")
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
