"""Gmsh models with physical groups, made with the gmsh Python package (the test extra)."""

from __future__ import annotations

import contextlib

import pytest


@contextlib.contextmanager
def _session(name: str):
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.add(name)
        yield gmsh
    finally:
        gmsh.finalize()


def _split_groups(gmsh, dim: int, split: float, end: float) -> None:
    """Physical groups of a model split at x = ``split`` and ending at x = 0 and x = ``end``:
    ``steel`` (1, x < split) and ``rubber`` (2) of dimension ``dim``, ``clamp`` (11, x = 0)
    and ``load`` (12, x = end) of dimension ``dim - 1``."""
    box = gmsh.model.getBoundingBox
    cells = [t for _, t in gmsh.model.getEntities(dim)]
    left = [t for t in cells if box(dim, t)[3] < split + 1e-6]
    sides = [t for _, t in gmsh.model.getEntities(dim - 1)]
    gmsh.model.addPhysicalGroup(dim - 1, [t for t in sides if box(dim - 1, t)[3] < 1e-6], 11, name="clamp")
    gmsh.model.addPhysicalGroup(dim - 1, [t for t in sides if box(dim - 1, t)[0] > end - 1e-6], 12, name="load")
    gmsh.model.addPhysicalGroup(dim, left, 1, name="steel")
    gmsh.model.addPhysicalGroup(dim, [t for t in cells if t not in left], 2, name="rubber")


def plate_with_hole(path, h: float = 0.1, version: float = 4.1, binary: bool = False) -> None:
    """A plate [0, 2] x [0, 1] with a hole of radius 0.2 at (0.5, 0.5), as two surfaces
    split at x = 1: physical surfaces ``steel`` (1, the left, with the hole) and ``rubber``
    (2), physical curves ``clamp`` (11, x = 0) and ``load`` (12, x = 2)."""
    with _session("plate") as gmsh:
        occ = gmsh.model.occ
        cut, _ = occ.cut([(2, occ.addRectangle(0, 0, 0, 1, 1))], [(2, occ.addDisk(0.5, 0.5, 0, 0.2, 0.2))])
        occ.fragment(cut, [(2, occ.addRectangle(1, 0, 0, 1, 1))])
        occ.synchronize()
        _split_groups(gmsh, 2, 1.0, 2.0)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.Binary", int(binary))
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))


def bracket(path, h: float = 0.25, point_group: bool = False, line_group: bool = False) -> None:
    """An L-bracket ([0, 2] x [0, 1] x [0, 1] minus [1, 2] x [0, 1] x [0.5, 1]) of
    tetrahedra, as two volumes split at x = 1: physical volumes ``steel`` (1, x < 1) and
    ``rubber`` (2), physical surfaces ``clamp`` (11, x = 0) and ``load`` (12, x = 2).
    ``point_group``/``line_group`` add a physical group of dimension 0/1 (``tip``)."""
    with _session("bracket") as gmsh:
        occ = gmsh.model.occ
        occ.fragment([(3, occ.addBox(0, 0, 0, 1, 1, 1))], [(3, occ.addBox(1, 0, 0, 1, 1, 0.5))])
        occ.synchronize()
        _split_groups(gmsh, 3, 1.0, 2.0)
        if point_group:
            gmsh.model.addPhysicalGroup(0, [gmsh.model.getEntities(0)[0][1]], 21, name="tip")
        if line_group:
            gmsh.model.addPhysicalGroup(1, [gmsh.model.getEntities(1)[0][1]], 22, name="tip")
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
