"""Distributed assembly and solve on PETSc (petsc4py, mpi4py): ``solver: {method: petsc}``,
run as ``mpirun -n N polyfem run CASE.yaml`` (one rank works too).

Every rank holds only its part of the mesh (:class:`~polyfem.mesh.partition.MeshPart`: its
cells and their halo; see :mod:`polyfem.mesh.distribute` for where parts come from) and
:func:`solve_part` solves on it: a DoF belongs to its vertex's owner (an edge DoF: to the
owner of its end with the lower global index), the global numbers of the part's other DoFs
come from their owners (:class:`DofNumbering`), and the rank runs the serial pipeline on its
part (:meth:`LinearProblem.system`: operator, load, Neumann and Dirichlet data) with the same
element code. The rows of the DoFs it owns are those of the whole mesh — every cell that
touches such a DoF, and every cell that a diamond or a virtual point of those cells reaches,
is in the halo, and the halo's own boundary touches none of them — so each rank sets only
its own rows: the MPIAIJ matrix is created from them with exact preallocation, no entries
travel. Dirichlet rows and columns are removed by MatZeroRowsColumns (the known values moved
to the right-hand side); the near-null space (constants, rigid-body modes) goes to GAMG;
CG's tolerance is on the true residual (``-ksp_norm_type unpreconditioned``); quadratic
elements get a two-level p-multigrid (:func:`p_multigrid`, GAMG on the vertex space). The
errors are sums over the ranks (:func:`part_errors`). :func:`solve` does the same from a
whole mesh on every rank and gathers the solution. Eigenproblems:
:mod:`polyfem.problems.distributed_eigen`; the mixed u–p formulation:
:mod:`polyfem.problems.distributed_mixed`.
"""

from __future__ import annotations

import os
import shlex
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import mass, mass_product, resolve
from polyfem.elements.base import DofLayout
from polyfem.errors import CaseError, SolverError
from polyfem.mesh.distribute import on_every_rank
from polyfem.mesh.partition import cell_submesh, mesh_part, sfc_partition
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


#: entries per row (per component) above which GAMG coarsens without its aggressive first level
WIDE_STENCIL = 50


@dataclass
class PetscSettings:
    ksp: str = "cg"
    #: ``auto``: hypre's BoomerAMG for scalar problems on wide stencils where PETSc has
    #: hypre, else GAMG (the mixed and eigen solves: GAMG)
    pc: str = "auto"
    options: str = ""
    tol: float = 1e-10
    max_it: int = 10_000


class DofNumbering:
    """The global numbering of the DoFs of a rank's part (vertex and edge DoFs).

    A DoF belongs to its vertex's owner (an edge DoF: to the owner of its end with the
    lower global index; that rank holds every cell at the edge). Each rank numbers its own
    DoFs by their global key (vertex; edge: both ends), after the DoFs of the lower ranks,
    so its rows are one contiguous block as MPIAIJ wants; a DoF it does not own gets its
    number from the owner (one all-to-all).

    Attributes
    ----------
    number : (n_part_dofs,) int64
        The global number of every DoF of the part (``layout`` order).
    owned : (n_owned,) int64
        The part's own DoFs, in the order of their global numbers.
    start, n_total : int
        The first global number of this rank's DoFs and the number of DoFs of the mesh.
    """

    def __init__(self, comm, part, layout):
        rank, size = comm.Get_rank(), comm.Get_size()
        key, owner = dof_keys(part, layout)
        mine = np.flatnonzero(owner == rank)
        mine = mine[np.argsort(key[mine], kind="stable")]
        counts = comm.allgather(len(mine))
        self.start, self.n_total = int(sum(counts[:rank])), int(sum(counts))
        self.owned = mine
        self.number = np.full(layout.n_dofs, -1, dtype=np.int64)
        self.number[mine] = self.start + np.arange(len(mine))
        others = np.flatnonzero(owner != rank)
        self._asked = [others[owner[others] == q] for q in range(size)]  # what this rank asks each owner
        requests = comm.alltoall([key[a] for a in self._asked])
        sorted_keys = key[mine]
        self._serve = []  # per asking rank: the positions in ``owned`` it asked for
        for q, keys in enumerate(requests):
            pos = np.searchsorted(sorted_keys, keys)
            if len(keys) and (pos.max(initial=0) >= len(sorted_keys) or not np.array_equal(sorted_keys[pos], keys)):
                raise SolverError(f"rank {rank}: rank {q} asked for DoFs this rank does not have (the parts do not "
                                  "fit together: are they of one mesh?)")
            self._serve.append(pos)
        answers = comm.alltoall([self.start + pos for pos in self._serve])
        for a, num in zip(self._asked, answers):
            self.number[a] = num

    def all_values(self, comm, own_values: np.ndarray) -> np.ndarray:
        """(n_part_dofs, ...) values at every DoF of the part from ``own_values`` (n_owned,
        ...) at this rank's own DoFs, the others from their owners."""
        own_values = np.asarray(own_values)
        out = np.empty((len(self.number),) + own_values.shape[1:], dtype=own_values.dtype)
        out[self.owned] = own_values
        got = comm.alltoall([own_values[pos] for pos in self._serve])
        for a, vals in zip(self._asked, got):
            out[a] = vals
        return out


def check_layout(layout) -> None:
    """Refuse a DoF layout the partition cannot share: DoFs inside faces or cells (SolverError)."""
    if (layout.entity_dim > 1).any():
        raise SolverError("solver.method: petsc: the element has DoFs inside faces (vr order 2 on non-planar faces) "
                          "or cells, which the partition does not share yet; use a serial solver (solver.method: "
                          "auto) or element: {name: vr, order: 2, face_dofs: never} (vertex and edge DoFs only, "
                          "which loses an order on non-planar faces)")


def dof_keys(part, layout) -> tuple[np.ndarray, np.ndarray]:
    """(global key, owning rank) of every DoF of a part: a vertex DoF's key is
    ``gid · (N + 1)``, an edge DoF's ``lo · (N + 1) + hi + 1`` (its ends' global indices,
    lo < hi; N the number of vertices); its owner is the owner of the vertex (of lo)."""
    m = part.mesh
    base = np.int64(part.n_global_vertices + 1)
    dim = layout.entity_dim
    check_layout(layout)
    key = np.empty(layout.n_dofs, dtype=np.int64)
    owner = np.empty(layout.n_dofs, dtype=np.int64)
    v = dim == 0
    g = part.gid[layout.entity[v]]
    key[v] = g * base
    owner[v] = part.owner[layout.entity[v]]
    e = dim == 1
    if e.any():
        ends = m.edges[layout.entity[e]]
        ge = part.gid[ends]
        key[e] = ge.min(axis=1) * base + ge.max(axis=1) + 1
        owner[e] = part.owner[part.lower_end(ends)]
    return key, owner


def solve(problem, mesh, element, settings: PetscSettings) -> Solution:
    """Solve ``problem`` on ``mesh`` (the whole mesh, on every rank) with ``element`` on all
    ranks of MPI.COMM_WORLD: each rank takes its part of the Morton partition
    (:func:`polyfem.mesh.partition.mesh_part`) and :func:`solve_part` solves; the solution
    is then gathered on every rank, in the DoF order of ``mesh``."""
    PETSc, MPI = petsc()
    comm = MPI.COMM_WORLD
    size = comm.Get_size()
    t0 = time.perf_counter()
    part = mesh_part(mesh, sfc_partition(mesh, size), comm.Get_rank())
    t_part = time.perf_counter() - t0
    ps = solve_part(problem, part, element, settings, comm=comm, errors=False)
    el = resolve(mesh, element)
    layout = el.layout(mesh)
    n, c = layout.n_dofs, problem.ncomp_of(mesh)
    t1 = time.perf_counter()
    owned = ps.info["numbering"].owned
    g = dof_map(mesh, layout, part.mesh, ps.info["layout"], part.gid)
    U = np.zeros((n, c))
    for idx, vals in comm.allgather((g[owned], ps.u.reshape(-1, c)[owned])):
        U[idx] = vals
    U = U if c > 1 else U[:, 0]
    timings = dict(ps.timings)
    timings["assembly"] += t_part
    timings["solve"] += time.perf_counter() - t1
    out = Solution(U, n * c, layout.positions, timings=timings, solver=ps.solver, n_dirichlet=ps.n_dirichlet,
                   info={k: v for k, v in ps.info.items() if k not in ("h", "layout", "numbering")})
    if problem.exact is not None:
        out.exact, out.errors = problem.errors(mesh, el, U)
    return out


def world(comm, part):
    """``comm`` (default MPI.COMM_WORLD), checked to have one rank per mesh part."""
    _, MPI = petsc()
    comm = MPI.COMM_WORLD if comm is None else comm
    if part.parts != comm.Get_size():
        raise SolverError(f"solver.method: petsc: {part.parts} mesh parts for {comm.Get_size()} ranks")
    return comm


def part_layout(part, element):
    """(element resolved on the part's mesh, its DoF layout); a SolverError for DoFs inside
    faces or cells, which have no owner rule (:func:`dof_keys`)."""
    el = resolve(part.mesh, element)
    layout = el.layout(part.mesh)
    dof_keys(part, layout)
    return el, layout


def aij(PETSc, comm, rows: sp.csr_matrix, n_cols_local: int, bsize: int = 1):
    """The assembled MPIAIJ matrix of this rank's ``rows`` (CSR, global columns; exact
    preallocation from the CSR structure), ``n_cols_local`` of its columns on this rank."""
    n_rows = comm.allreduce(rows.shape[0])
    M = PETSc.Mat().createAIJ(size=((rows.shape[0], n_rows), (n_cols_local, rows.shape[1])), bsize=bsize, comm=comm,
                              csr=(rows.indptr.astype(PETSc.IntType), rows.indices.astype(PETSc.IntType), rows.data))
    M.assemble()
    return M


def solve_part(problem, part, element, settings: PetscSettings, comm=None, errors: bool = True) -> Solution:
    """Solve ``problem`` with ``element`` on a distributed mesh: every rank of ``comm``
    (default MPI.COMM_WORLD) calls it with its :class:`~polyfem.mesh.partition.MeshPart`.

    Returns
    -------
    Solution
        On this rank: ``u`` at every DoF of the part (its halo included), ``exact`` there,
        and the errors of the whole mesh (reduced over the ranks); in ``info``: ``h`` the
        whole mesh's mean edge length, ``layout`` the part's DoF layout, ``numbering`` its
        :class:`DofNumbering`.
    """
    PETSc, MPI = petsc()
    comm = world(comm, part)
    size = comm.Get_size()
    timings = {}
    t0 = time.perf_counter()
    mesh = part.mesh
    # an error on one rank is raised on every rank (no rank waits forever)
    el, layout = on_every_rank(comm, lambda: part_layout(part, element))
    numbering = DofNumbering(comm, part, layout)
    c = problem.ncomp_of(mesh)
    start, nloc, N = numbering.start * c, len(numbering.owned) * c, numbering.n_total * c
    Kr, b_loc, u_loc, fix_loc, near = on_every_rank(comm, lambda: _local_rows(problem, mesh, el, layout, numbering,
                                                                              c, N))
    w = None
    if comm.allreduce(int(fix_loc.sum())) == 0:
        if problem.constraint != "mean" or c != 1:
            raise SolverError("the system is singular: no DoF has a Dirichlet condition, so the solution is fixed only "
                              "up to a constant" + (" or rigid motion" if c > 1 else "") + ". Add a Dirichlet boundary "
                              "part" + (", or set constraint: mean" if c == 1 else "") + ".")
        # constraint: mean (one connected mesh): the load made compatible with the lumped mass
        # weights, as the serial path does; CG on the constants' complement; the mean set after
        w = np.asarray(mass(mesh, el, lumped=True).sum(axis=1)).ravel()[numbering.owned]
        sb, sw = comm.allreduce(np.array([b_loc.sum(), w.sum()]))
        b_loc = b_loc - w * sb / sw
    coarse = None
    if (layout.entity_dim == 1).any():  # quadratic: p-multigrid on the vertex space
        coarse = coarse_space(comm, part, layout, numbering, c,
                              problem.near_null(mesh, layout.positions, np.arange(layout.n_dofs * c)))
    own, its, residual, n_fixed, solver = _petsc_solve(PETSc, MPI, comm, Kr, b_loc, u_loc, fix_loc, near,
                                                       (start, nloc, N, c), settings, timings, t0, mean=w is not None,
                                                       coarse=coarse)
    if w is not None:
        want = 0.0
        if problem.exact is not None:
            target = problem.nodal_exact(mesh, el)[numbering.owned, 0]
            want = comm.allreduce(float(w @ target)) / sw
        own = own + (want - comm.allreduce(float(w @ own)) / sw)
    t1 = time.perf_counter()
    U = numbering.all_values(comm, own.reshape(-1, c))
    timings["solve"] += time.perf_counter() - t1
    t1 = time.perf_counter()
    out = Solution(U if c > 1 else U[:, 0], N, layout.positions, timings=timings, solver=solver,
                   n_dirichlet=n_fixed, info={"iterations": its, "residual": residual, "ranks": size,
                                              "h": mean_edge_length(comm, part), "layout": layout,
                                              "numbering": numbering})
    if errors and problem.exact is not None:
        out.exact, out.errors = part_errors(comm, problem, part, element, el, layout, numbering, U)
        timings["errors"] = time.perf_counter() - t1
    return out


def mean_edge_length(comm, part) -> float:
    """The mean edge length of the whole mesh: every edge counted by the owner of its end
    with the lower global index."""
    m = part.mesh
    mine = part.owner[part.lower_end(m.edges)] == part.rank
    total, count = comm.allreduce(np.array([m.edge_lengths[mine].sum(), mine.sum()], dtype=float))
    return float(total / max(count, 1.0))


def part_errors(comm, problem, part, element, el, layout, numbering, U, **gradient_args) -> tuple[np.ndarray, dict]:
    """(exact values at the part's DoFs, the errors of the whole mesh) from the solution
    ``U`` at the part's DoFs, each a sum over the ranks:

    - ``rmse`` and ``max`` over the DoFs each rank owns;
    - ``l2``, ``h1`` and ``energy`` over each rank's own cells, for elements whose mass and
      gradient points belong to one cell each (``cell_additive``);
    - for the others (diamond, whose diamonds span two cells): ``l2`` = sqrt(eᵀ M e) as Σ
      over each rank's own rows of e_i (M e)_i (the rows of its own DoFs are those of the
      whole mesh, as the stiffness rows); ``h1`` and ``energy`` over the gradient points of
      the facets each rank owns (:meth:`MeshPart.owned_facets`): the part holds both cells
      of such a facet and the solution at all their DoFs, so its diamond is the whole mesh's.

    ``gradient_args`` go to the problem's ``gradient_errors`` (the mixed formulation's
    ``pressure_error``)."""
    exact = problem.nodal_exact(part.mesh, el)
    c = exact.shape[1]
    Ur = np.asarray(U).reshape(-1, c)
    E = Ur - exact
    own = numbering.owned
    e = np.sqrt((E**2).sum(axis=1))[own]
    local = {"rmse": float((e**2).sum())}
    if el.cell_additive or part.parts == 1:
        # cell by cell: the squared norms on the rank's own cells add up to the whole mesh's
        own_mesh, vmap = (part.mesh, np.arange(part.mesh.n_vertices)) if part.owned.all() else \
            cell_submesh(part.mesh, np.flatnonzero(part.owned))
        own_el = resolve(own_mesh, element)
        g = dof_map(part.mesh, layout, own_mesh, own_el.layout(own_mesh), vmap)
        _, norms = problem.errors(own_mesh, own_el, Ur[g] if c > 1 else Ur[g, 0], **gradient_args)
        local |= {k: v * v for k, v in norms.items() if k in ("l2", "h1", "energy")}
    else:
        if "mass" in getattr(el, "operators", ("mass",)):  # eᵀMe from the rank's own (exact) rows
            local["l2"] = float(sum((E[own, k] * mass_product(part.mesh, el, E[:, k])[own]).sum() for k in range(c)))
        keep = part.owned_facets() if el.gradient_support == "facet" else part.owned
        local |= problem.gradient_errors(part.mesh, el, Ur, keep=keep, **gradient_args)
    keys = sorted(local)
    total = dict(zip(keys, comm.allreduce(np.array([local[k] for k in keys]))))
    out = {"rmse": float(np.sqrt(total["rmse"] / numbering.n_total)),
           "max": float(max(comm.allgather(float(e.max(initial=0.0)))))}
    out |= {k: float(np.sqrt(max(total[k], 0.0))) for k in keys if k != "rmse"}
    return (exact if c > 1 else exact[:, 0]), out


def concrete_pc(pc: str) -> str:
    """The PETSc preconditioner of ``solver.pc`` where ``auto`` does not choose by the
    stencil (the mixed and eigen solves): GAMG."""
    return "gamg" if pc == "auto" else pc


def set_options(PETSc, obj, options: str, example: str = "-ksp_type cg -pc_type gamg",
                defaults: dict | None = None) -> list[str]:
    """Apply the PETSc options string ``options`` (``solver.petsc_options``) to the KSP or
    EPS ``obj``, under a prefix of its own, after polyfem's ``defaults`` (option name ->
    value, which the string may override); returns the keys inserted, to be removed from
    PETSc's options database after the solve (it is global: an option left there would
    change every later solve)."""
    if not options and not defaults:
        return []
    prefix = "polyfem_"
    obj.setOptionsPrefix(prefix)
    opts = PETSc.Options()
    inserted = []
    for key, value in (defaults or {}).items():
        opts[prefix + key] = value
        inserted.append(prefix + key)
    words = shlex.split(options or "")
    i = 0
    while i < len(words):
        if not words[i].startswith("-"):
            for key in inserted:
                opts.delValue(key)
            raise SolverError(f"solver.petsc_options: {words[i]!r} is not an option (options start with -, "
                              f"e.g. \"{example}\")")
        key = prefix + words[i].lstrip("-")
        value = words[i + 1] if i + 1 < len(words) and not words[i + 1].startswith("-") else None
        opts[key] = value
        inserted.append(key)
        i += 2 if value is not None else 1
    try:
        obj.setFromOptions()
    except (PETSc.Error, SystemError) as exc:  # slepc4py's EPS reports an unknown type as SystemError
        for key in inserted:
            opts.delValue(key)
        first = str(exc.__cause__ or exc).strip().splitlines()[0]
        raise SolverError(f"solver.petsc_options: PETSc refused {options!r} ({first}); a type that "
                          "this PETSc was not built with?") from None
    return inserted


def set_near_null_space(PETSc, MPI, comm, A, near) -> None:
    """Give the PETSc matrix ``A`` the near-null space of the columns of ``near`` (this
    rank's rows; None on a rank without any), orthonormalized: GAMG takes the span."""
    k = comm.allreduce(0 if near is None else np.asarray(near).shape[1], op=MPI.MAX)
    if not k:
        return
    vecs = []
    for j in range(k):
        v = A.createVecRight()
        v.setArray(np.asarray(near)[:, j] if near is not None else np.zeros(v.getLocalSize()))
        for w in vecs:  # Gram–Schmidt
            v.axpy(-v.dot(w), w)
        nv = v.norm()
        if nv > 0:
            v.scale(1.0 / nv)
            vecs.append(v)
    A.setNearNullSpace(PETSc.NullSpace().create(vectors=vecs, comm=comm))


@dataclass
class CoarseSpace:
    """The vertex space of a quadratic layout on a distributed mesh (the coarse level of
    :func:`p_multigrid`): ``V`` (this rank's fine unknowns, all coarse unknowns) CSR with
    global columns, the linear interpolation from the vertices (1 at a vertex DoF, ½ ½ at
    an edge's ends); ``n_local`` this rank's coarse unknowns (its own vertices × c),
    ``n_total`` all of them; ``near`` the near-null space at this rank's coarse unknowns."""

    V: sp.csr_matrix
    n_local: int
    n_total: int
    near: np.ndarray | None


def coarse_space(comm, part, layout, numbering, c: int, near=None) -> CoarseSpace | None:
    """The :class:`CoarseSpace` of a part's quadratic ``layout`` (None for vertex layouts);
    ``near`` (n_dofs·c, k) the fine near-null space at all DoFs of the part."""
    V = layout.vertex_interpolation(part.mesh)
    if V is None:
        return None
    vertices = DofNumbering(comm, part, DofLayout.vertices(part.mesh))
    if c > 1:
        V = sp.kron(V, sp.identity(c), format="csr")
    rows = (numbering.owned[:, None] * c + np.arange(c)).ravel()
    Vr = sp.csr_matrix(V)[rows].tocoo()
    cols = vertices.number[Vr.col // c] * c + Vr.col % c
    n_total = vertices.n_total * c
    Vg = sp.csr_matrix((Vr.data, (Vr.row, cols)), shape=(len(rows), n_total))
    Vg.sort_indices()
    near_c = None
    if near is not None:
        vd = layout.vertex_dofs[vertices.owned]  # the fine DoF of every own vertex, in coarse order
        near_c = np.asarray(near)[(vd[:, None] * c + np.arange(c)).ravel()]
    return CoarseSpace(Vg, len(vertices.owned) * c, n_total, near_c)


def p_multigrid(PETSc, MPI, comm, pc, A, coarse: CoarseSpace) -> None:
    """Make ``pc`` the two-level p-multigrid of the quadratic operator ``A`` (PCMG), as the
    serial path's (:mod:`polyfem.solvers`): two symmetric SOR sweeps on the quadratic
    system around six GAMG V-cycles on the vertex space Vᵀ A V (a fixed number, so the
    cycle is a linear operator for CG). GAMG on the quadratic system itself converges
    slowly: more than 400 CG iterations on a 12 000-unknown vr order 2 elasticity system
    of Voronoi polyhedra, where this cycle takes about 70; with two V-cycles it takes about
    105 (GAMG is weak on the vertex-space operator, as on linear vr, docs/distributed.md)."""
    Vm = aij(PETSc, comm, coarse.V, coarse.n_local)
    Ac = A.ptap(Vm)
    set_near_null_space(PETSc, MPI, comm, Ac, coarse.near)
    pc.setType("mg")
    pc.setMGLevels(2)
    pc.setMGType(PETSc.PC.MGType.MULTIPLICATIVE)
    pc.setMGInterpolation(1, Vm)
    low = pc.getMGCoarseSolve()
    low.setOperators(Ac, Ac)
    low.setType("richardson")
    low.setTolerances(max_it=6)
    low.setNormType(PETSc.KSP.NormType.NONE)
    low.getPC().setType("gamg")
    smooth = pc.getMGSmoother(1)
    smooth.setType("richardson")
    smooth.setTolerances(max_it=2)
    smooth.getPC().setType("sor")  # PETSc's default: a symmetric sweep on each rank's rows
    Vm.destroy()
    Ac.destroy()


def _petsc_solve(PETSc, MPI, comm, Kr, b_loc, u_loc, fix_loc, near, sizes, settings, timings, t0, mean=False,
                 coarse=None):
    """Create the MPIAIJ matrix from this rank's rows, apply the Dirichlet rows (or, with
    ``mean``, give it the constants as null space), solve.
    Returns (this rank's solution values, iterations, true relative residual, Dirichlet
    unknowns, solver name)."""
    start, nloc, N, c = sizes
    A = aij(PETSc, comm, Kr, nloc, bsize=c)
    bvec = A.createVecLeft()
    bvec.setArray(b_loc)
    x = A.createVecRight()
    x.setArray(np.where(fix_loc, u_loc, 0.0))
    fixed_rows = (start + np.flatnonzero(fix_loc)).astype(PETSc.IntType)
    A.zeroRowsColumns(fixed_rows, diag=1.0, x=x, b=bvec)
    n_fixed = comm.allreduce(int(fix_loc.sum()))
    if mean:
        constants = PETSc.NullSpace().create(constant=True, comm=comm)
        A.setNullSpace(constants)
        A.setTransposeNullSpace(constants)
    set_near_null_space(PETSc, MPI, comm, A, near)
    timings["assembly"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    try:
        ksp.setType(settings.ksp)
    except PETSc.Error:
        raise SolverError(f"solver.ksp: PETSc has no Krylov method {settings.ksp!r} (e.g. cg, gmres, minres)") from None
    wide = coarse is None and comm.allreduce(Kr.nnz) > WIDE_STENCIL * c * max(N, 1)
    pc_type = settings.pc
    if pc_type == "auto":
        # vr and diamond on polyhedra couple every vertex of a cell (70-450 entries per row):
        # there GAMG's aggregation needs 60-100 CG iterations, hypre's classical AMG about 10
        # (docs/distributed.md); elasticity keeps GAMG with the rigid motions
        pc_type = "hypre" if wide and c == 1 and PETSc.Sys.hasExternalPackage("hypre") else "gamg"
    if coarse is not None and pc_type == "gamg":
        p_multigrid(PETSc, MPI, comm, ksp.getPC(), A, coarse)
    else:
        try:
            ksp.getPC().setType(pc_type)
        except PETSc.Error:
            raise SolverError(f"solver.pc: PETSc has no preconditioner {pc_type!r} (e.g. auto, gamg, hypre, "
                              "jacobi)") from None
    ksp.setTolerances(rtol=settings.tol, atol=0.0, max_it=settings.max_it)
    ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
    defaults = {}
    if wide and pc_type == "gamg":
        # on wide stencils GAMG's aggressive (squared-graph) first coarsening takes 1.5-2x
        # more CG iterations and time; on narrow stencils (P1) it is the faster choice
        defaults["pc_gamg_aggressive_coarsening"] = "0"
    if pc_type == "hypre" and settings.pc == "auto":
        # BoomerAMG with the coarsening and interpolation meant for 3D (HMIS, extended+i,
        # strength 0.5: Yang 2006, Appl. Numer. Math. 56): a third of the default's setup
        defaults |= {"pc_hypre_type": "boomeramg", "pc_hypre_boomeramg_coarsen_type": "HMIS",
                     "pc_hypre_boomeramg_interp_type": "ext+i", "pc_hypre_boomeramg_strong_threshold": "0.5"}
    inserted = set_options(PETSc, ksp, settings.options, defaults=defaults)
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
    own = sol.getArray().copy()
    timings["solve"] = time.perf_counter() - t1
    size = comm.Get_size()
    pc_name = ksp.getPC().getType()
    pc_name = "p-multigrid(gamg)" if coarse is not None and pc_name == "mg" else pc_name
    solver = f"petsc {ksp.getType()}/{pc_name} on {size} rank{'s' if size > 1 else ''}"
    for obj in (ksp, A, bvec, x, sol, r):
        obj.destroy()
    return own, int(its), float(residual), n_fixed, solver


def owned_rows(K, numbering, c: int, N: int) -> sp.csr_matrix:
    """The rows of this rank's own DoFs of the part's matrix ``K`` (interleaved, ``c``
    components), with the global column numbers of :class:`DofNumbering` (``N`` columns)."""
    rows = (numbering.owned[:, None] * c + np.arange(c)[None, :]).ravel()
    Kr = sp.csr_matrix(K)[rows]
    col_new = numbering.number[Kr.indices // c] * c + Kr.indices % c
    Kr = sp.csr_matrix((Kr.data, col_new, Kr.indptr), shape=(len(rows), N))
    Kr.sort_indices()
    return Kr


def _local_rows(problem, mesh, el, layout, numbering, c, N):
    """This rank's rows: (K rows (CSR, global columns), b, Dirichlet values, fixed mask,
    near-null rows), from the serial pipeline on its part (halo)."""
    K, b, u, fixed, _, _ = problem.system(mesh, el, part=True)
    rows = (numbering.owned[:, None] * c + np.arange(c)[None, :]).ravel()
    Kr = owned_rows(K, numbering, c, N)
    near = problem.near_null(mesh, layout.positions, np.arange(layout.n_dofs * c))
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
