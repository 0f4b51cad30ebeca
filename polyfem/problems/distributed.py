"""Distributed assembly and solve on PETSc (petsc4py, mpi4py): ``solver: {method: petsc}``,
run as ``mpirun -n N polyfem run CASE.yaml`` (one rank works too).

The cells are cut into N parts along a Morton curve of their centroids
(:func:`polyfem.mesh.partition.sfc_partition`). A DoF belongs to the lowest part among
the cells at its vertex (an edge DoF: at its first vertex). Each rank then builds the mesh of
its *halo*: the cells at the vertices of its DoFs and their face (edge) neighbours, and runs
the serial pipeline on it (:meth:`LinearProblem.system`: operator, load, Neumann and
Dirichlet data) with the same element code. The rows of the DoFs it owns are those of the
whole mesh — every cell that touches such a DoF, and every cell that a diamond or a
virtual point of those cells reaches, is in the halo, and the halo's own boundary touches
none of them — so each rank sets only its own rows: the MPIAIJ matrix is created from
them with exact preallocation, no entries travel. Dirichlet rows and columns are removed
by MatZeroRowsColumns (the known values moved to the right-hand side); the near-null space
(constants, rigid-body modes) goes to GAMG; CG's tolerance is on the true residual
(``-ksp_norm_type unpreconditioned``). The solution is gathered on every rank, and the
errors and the output are computed from it as in the serial path (serial parts).
"""

from __future__ import annotations

import os
import shlex
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import resolve
from polyfem.errors import CaseError, ElementError, MeshError, PolyfemError, SolverError
from polyfem.mesh.partition import cell_submesh, sfc_partition
from polyfem.problems.base import Solution

MPI_EXTRA = 'pip install -e ".[mpi]"'


def petsc():
    """(PETSc, MPI) modules, or a SolverError naming the extra that installs them."""
    try:
        from mpi4py import MPI
        from petsc4py import PETSc
    except ImportError as exc:
        raise SolverError(f"solver.method: petsc needs petsc4py and mpi4py ({exc.name} is missing): {MPI_EXTRA}") from None
    return PETSc, MPI


def world_rank() -> int:
    """This process's rank under mpirun (Open MPI, MPICH, PMIx set it in the environment);
    0 otherwise. Read without initializing MPI."""
    for key in ("OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"):
        if key in os.environ:
            return int(os.environ[key])
    return 0


@dataclass
class PetscSettings:
    ksp: str = "cg"
    pc: str = "gamg"
    options: str = ""
    tol: float = 1e-10
    max_it: int = 10_000


def dof_owners(mesh, layout, part: np.ndarray) -> np.ndarray:
    """(n_dofs,) the part owning each DoF: the lowest part among the cells at its vertex (an
    edge DoF's first vertex)."""
    cv = mesh.cell_vertices
    vown = np.full(mesh.n_vertices, np.iinfo(np.int64).max)
    np.minimum.at(vown, cv.values, part[cv.row_of])
    own = np.empty(layout.n_dofs, dtype=np.int64)
    v = layout.entity_dim == 0
    own[v] = vown[layout.entity[v]]
    e = layout.entity_dim == 1
    if e.any():
        ends = mesh.edges[layout.entity[e]]
        own[e] = vown[ends[:, 0]]
    return own


def halo(mesh, vertices: np.ndarray) -> np.ndarray:
    """The cells at ``vertices`` and their neighbours across faces (volume) or edges."""
    cv = mesh.cell_vertices
    at = np.zeros(mesh.n_vertices, dtype=bool)
    at[vertices] = True
    cells = np.zeros(mesh.n_cells, dtype=bool)
    cells[cv.row_of[at[cv.values]]] = True
    if mesh.kind == "volume":
        fc = mesh.face_cells
        mine = np.zeros(mesh.n_faces, dtype=bool)
        mine[mesh.cells.values[cells[mesh.cells.row_of]]] = True
        nb = fc[mine].ravel()
    else:
        f = mesh.faces
        edges = np.zeros(mesh.n_edges, dtype=bool)
        edges[mesh.face_edges[cells[f.row_of]]] = True
        nb = f.row_of[edges[mesh.face_edges]]
    cells[nb[nb >= 0]] = True
    return np.flatnonzero(cells)


def solve(problem, mesh, element, settings: PetscSettings) -> Solution:
    """Solve ``problem`` on ``mesh`` with ``element`` on all ranks of MPI.COMM_WORLD."""
    PETSc, MPI = petsc()
    comm = MPI.COMM_WORLD
    rank, size = comm.Get_rank(), comm.Get_size()
    timings = {}
    t0 = time.perf_counter()
    el = resolve(mesh, element)
    layout = el.layout(mesh)
    if (layout.entity_dim > 1).any():
        raise SolverError(f"solver.method: petsc: element {el.name!r} has DoFs inside faces; use another solver")
    c = problem.ncomp_of(mesh)
    n = layout.n_dofs
    part = sfc_partition(mesh, size)
    owner = dof_owners(mesh, layout, part)
    mine = np.flatnonzero(owner == rank)
    verts = layout.entity[mine][layout.entity_dim[mine] == 0]
    edge_dofs = mine[layout.entity_dim[mine] == 1]
    if len(edge_dofs):
        verts = np.union1d(verts, mesh.edges[layout.entity[edge_dofs]].ravel())
    cells = halo(mesh, verts) if len(verts) else np.zeros(0, dtype=np.int64)
    # the global numbering: by owner, then by DoF (each rank's rows contiguous)
    order = np.lexsort((np.arange(n), owner))
    new = np.empty(n, dtype=np.int64)
    new[order] = np.arange(n)
    counts = np.bincount(owner, minlength=size)
    start = int(counts[:rank].sum()) * c
    nloc = int(counts[rank]) * c
    N = n * c
    try:  # the local part; an error on one rank is raised on every rank (no rank waits forever)
        Kr, b_loc, u_loc, fix_loc, near = _local_rows(problem, mesh, element, layout, cells, mine, new, c, N)
        if Kr.shape[0] != nloc:
            raise SolverError(f"rank {rank}: {Kr.shape[0]} rows assembled for {nloc} owned unknowns (halo too small)")
        failure = None
    except PolyfemError as exc:
        failure = (type(exc).__name__, str(exc))
    failures = [f for f in comm.allgather(failure) if f is not None]
    if failures:
        kind, msg = failures[0]
        raise {"CaseError": CaseError, "ElementError": ElementError, "MeshError": MeshError}.get(kind, SolverError)(msg)
    A = PETSc.Mat().createAIJ(size=((nloc, N), (nloc, N)), bsize=c, csr=(Kr.indptr.astype(PETSc.IntType),
                              Kr.indices.astype(PETSc.IntType), Kr.data), comm=comm)
    A.assemble()
    bvec = A.createVecLeft()
    bvec.setArray(b_loc)
    x = A.createVecRight()
    x.setArray(np.where(fix_loc, u_loc, 0.0))
    fixed_rows = (start + np.flatnonzero(fix_loc)).astype(PETSc.IntType)
    A.zeroRowsColumns(fixed_rows, diag=1.0, x=x, b=bvec)
    n_fixed = comm.allreduce(int(fix_loc.sum()))
    if n_fixed == 0:
        raise SolverError("solver.method: petsc needs Dirichlet conditions: the system has none")
    k = comm.allreduce(0 if near is None else near.shape[1], op=MPI.MAX)
    if k:
        vecs = []
        for j in range(k):
            v = A.createVecRight()
            col = near[:, j] if near is not None else np.zeros(nloc)
            v.setArray(col)
            for w in vecs:  # Gram–Schmidt (GAMG takes the span)
                v.axpy(-v.dot(w), w)
            nv = v.norm()
            if nv > 0:
                v.scale(1.0 / nv)
                vecs.append(v)
        A.setNearNullSpace(PETSc.NullSpace().create(vectors=vecs, comm=comm))
    timings["assembly"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    try:
        ksp.setType(settings.ksp)
    except PETSc.Error:
        raise SolverError(f"solver.ksp: PETSc has no Krylov method {settings.ksp!r} (e.g. cg, gmres, minres)") from None
    try:
        ksp.getPC().setType(settings.pc)
    except PETSc.Error:
        raise SolverError(f"solver.pc: PETSc has no preconditioner {settings.pc!r} (e.g. gamg, hypre, jacobi)") from None
    ksp.setTolerances(rtol=settings.tol, atol=0.0, max_it=settings.max_it)
    ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
    inserted = []
    if settings.options:
        # under a prefix of this solve's own, removed afterwards: PETSc's options database
        # is global, and an option left there would change every later solve
        prefix = "polyfem_"
        ksp.setOptionsPrefix(prefix)
        opts = PETSc.Options()
        words = shlex.split(settings.options)
        i = 0
        while i < len(words):
            if not words[i].startswith("-"):
                raise SolverError(f"solver.petsc_options: {words[i]!r} is not an option (options start with -, "
                                  "e.g. \"-ksp_type cg -pc_type gamg\")")
            key = prefix + words[i].lstrip("-")
            value = words[i + 1] if i + 1 < len(words) and not words[i + 1].startswith("-") else None
            opts[key] = value
            inserted.append(key)
            i += 2 if value is not None else 1
        try:
            ksp.setFromOptions()
        except PETSc.Error as exc:
            for key in inserted:
                opts.delValue(key)
            first = str(exc).strip().splitlines()[0]
            raise SolverError(f"solver.petsc_options: PETSc refused {settings.options!r} ({first}); a type that "
                              "this PETSc was not built with?") from None
    ksp.setInitialGuessNonzero(False)
    sol = x.duplicate()
    try:
        ksp.solve(bvec, sol)
    except PETSc.Error as exc:
        raise SolverError(f"PETSc {ksp.getType()}/{ksp.getPC().getType()} failed ({exc}); check "
                          "solver.petsc_options") from None
    for key in inserted:
        PETSc.Options().delValue(key)
    reason = ksp.getConvergedReason()
    its = ksp.getIterationNumber()
    if reason < 0:
        raise SolverError(f"PETSc {ksp.getType()}/{ksp.getPC().getType()} did not converge (reason {reason} after "
                          f"{its} iterations, rtol {settings.tol:g}); try other ksp/pc settings")
    r = bvec.duplicate()
    A.mult(sol, r)
    r.aypx(-1.0, bvec)
    residual = r.norm() / max(bvec.norm(), 1e-300)
    parts = comm.allgather(sol.getArray().copy())
    timings["solve"] = time.perf_counter() - t1
    u_new = np.concatenate(parts)
    u_all = u_new.reshape(n, c)[new].reshape(-1)
    U = u_all.reshape(n, c) if c > 1 else u_all
    out = Solution(U, n * c, layout.positions, timings=timings, solver=f"petsc {ksp.getType()}/{ksp.getPC().getType()}"
                   f" on {size} rank{'s' if size > 1 else ''}", n_dirichlet=n_fixed,
                   info={"iterations": int(its), "residual": float(residual), "ranks": size})
    for obj in (ksp, A, bvec, x, sol, r):
        obj.destroy()
    if problem.exact is not None:
        out.exact, out.errors = problem.errors(mesh, el, U)
    return out


def _local_rows(problem, mesh, element, layout, cells, mine, new, c, N):
    """This rank's rows: (K rows (CSR, global columns), b, Dirichlet values, fixed mask,
    near-null rows), from the serial pipeline on its halo."""
    if not len(cells):
        return sp.csr_matrix((0, N)), np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool), None
    # one part (or a halo of every cell): the mesh itself, not a copy to validate again
    sub, vmap = (mesh, np.arange(mesh.n_vertices)) if len(cells) == mesh.n_cells else cell_submesh(mesh, cells)
    sel = resolve(sub, element)
    K, b, u, fixed, shift, _ = problem.system(sub, sel)
    if shift is not None:
        raise SolverError("solver.method: petsc needs Dirichlet conditions (a mean-value constraint is not "
                          "distributed)")
    sub_layout = sel.layout(sub)
    g = dof_map(mesh, layout, sub, sub_layout, vmap)
    # the sub unknowns of this rank's rows, in the order of the global numbering
    sub_dofs = np.flatnonzero(np.isin(g, mine))
    sub_dofs = sub_dofs[np.argsort(new[g[sub_dofs]])]
    rows = (sub_dofs[:, None] * c + np.arange(c)[None, :]).ravel()
    Kr = sp.csr_matrix(K)[rows]
    col_new = new[g[Kr.indices // c]] * c + Kr.indices % c
    Kr = sp.csr_matrix((Kr.data, col_new, Kr.indptr), shape=(len(rows), N))
    Kr.sort_indices()
    near = problem.near_null(sub, sub_layout.positions, np.arange(sub_layout.n_dofs * c))
    return Kr, b[rows], u[rows], fixed[rows], None if near is None else np.asarray(near)[rows]


def dof_map(mesh, layout, sub, sub_layout, vmap) -> np.ndarray:
    """The global DoF of every DoF of a halo mesh ``sub`` (vertices through ``vmap``, edge
    DoFs through the global edge of their end vertices)."""
    vdof = np.full(mesh.n_vertices, -1)
    v = layout.entity_dim == 0
    vdof[layout.entity[v]] = np.flatnonzero(v)
    out = np.full(sub_layout.n_dofs, -1)
    sv = sub_layout.entity_dim == 0
    out[sv] = vdof[vmap[sub_layout.entity[sv]]]
    se = sub_layout.entity_dim == 1
    if se.any():
        edof = np.full(mesh.n_edges, -1)
        e = layout.entity_dim == 1
        edof[layout.entity[e]] = np.flatnonzero(e)
        ends = vmap[sub.edges[sub_layout.entity[se]]]
        out[se] = edof[mesh.edge_index(ends[:, 0], ends[:, 1])]
    if (out < 0).any():
        raise CaseError("solver.method: petsc: a DoF of a rank's cells has no global DoF (internal error)")
    return out
