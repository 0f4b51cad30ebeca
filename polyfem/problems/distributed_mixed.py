"""The mixed (u–p) formulation of elasticity on PETSc: ``formulation: mixed`` with
``solver: {method: petsc}``, run as ``mpirun -n N polyfem run CASE.yaml``.

Each rank forms the serial system of its part (:meth:`Elasticity.mixed_system`: the
deviatoric block A, the divergence B, C = M_p/λ, the cell bubbles condensed cell by cell)
and keeps the rows of its own DoFs — displacement DoFs and pressure DoFs (the vertices)
belong to their vertex's owner, so these rows are those of the whole mesh, as for the
linear problems (:mod:`polyfem.problems.distributed`). The global unknowns are numbered
rank by rank, each rank's displacements then its pressures, so that every rank's rows are
one block of the MPIAIJ matrix

    [A   Bᵀ]
    [B  −C ].

Dirichlet displacements are removed by MatZeroRowsColumns; with λ = inf and the whole
boundary clamped the pressure is fixed up to a constant, pinned at one DoF and shifted to
the exact pressure's mean (zero without one), as the serial path does. MINRES runs with the
block-diagonal preconditioner diag(A, (1/(2μ) + 1/λ) diag M_p) (Silvester & Wathen 1994,
SIAM J. Numer. Anal. 31(5)): PCFIELDSPLIT (additive) with GAMG and the rigid-body modes on
the displacement block and Jacobi on the pressure diagonal. PETSc's MINRES stops on the
preconditioned residual; the true relative residual is reported.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from polyfem import expressions as ex
from polyfem.errors import SolverError
from polyfem.mesh.distribute import on_every_rank
from polyfem.problems.base import Solution
from polyfem.problems.distributed import (DofNumbering, PetscSettings, aij, coarse_space, concrete_pc, mean_edge_length,
                                          p_multigrid, part_errors, part_layout, petsc, set_near_null_space, set_options,
                                          world)


def _combined(comm, num_u, num_p, c):
    """The global unknown of every displacement component and pressure DoF of the part:
    rank r's block is its displacements (interleaved) then its pressures."""
    nu, npr = len(num_u.owned) * c, len(num_p.owned)
    sizes = np.array(comm.allgather((nu, npr, num_u.start, num_p.start)), dtype=np.int64)
    cstart = np.concatenate([[0], np.cumsum(sizes[:, 0] + sizes[:, 1])[:-1]])
    ustart, pstart = sizes[:, 2], sizes[:, 3]
    q = np.searchsorted(ustart, num_u.number, side="right") - 1  # the owner of each displacement DoF
    ucol = ((cstart[q] + (num_u.number - ustart[q]) * c)[:, None] + np.arange(c)).ravel()
    q = np.searchsorted(pstart, num_p.number, side="right") - 1
    pcol = cstart[q] + sizes[q, 0] + (num_p.number - pstart[q])
    return ucol, pcol, int(cstart[comm.Get_rank()]), int((sizes[:, 0] + sizes[:, 1]).sum())


def _rows(M, rows, cols, offset: int = 0):
    """(values, local rows + ``offset``, global columns) of the rows ``rows`` of the part's
    matrix ``M``, its columns mapped by ``cols``."""
    R = sp.csr_matrix(M)[rows].tocoo()
    return R.data, R.row + offset, cols[R.col]


def _csr(blocks, n_rows: int, n_cols: int) -> sp.csr_matrix:
    """The CSR matrix of (values, rows, columns) blocks, duplicates summed, explicit zeros kept."""
    data, row, col = (np.concatenate(x) for x in zip(*blocks))
    M = sp.csr_matrix((data, (row, col)), shape=(n_rows, n_cols))
    M.sort_indices()
    return M


def mixed_part(problem, part, element, settings: PetscSettings, comm=None) -> Solution:
    """Solve the mixed formulation of the elasticity ``problem`` on a distributed mesh:
    every rank of ``comm`` (default MPI.COMM_WORLD) calls it with its
    :class:`~polyfem.mesh.partition.MeshPart`.

    Returns
    -------
    Solution
        On this rank: ``u`` (n_part_dofs, d) at every displacement DoF of the part,
        ``info["pressure"]`` at its pressure DoFs (its vertices), the errors of the whole
        mesh (``energy`` of the u–p form, ``pressure_l2``), reduced over the ranks.
    """
    PETSc, MPI = petsc()
    comm = world(comm, part)
    size, rank = comm.Get_size(), comm.Get_rank()
    t0 = time.perf_counter()
    mesh = part.mesh
    c = problem.ncomp_of(mesh)

    def system():
        el, layout = part_layout(part, element)
        ms = problem.mixed_system(mesh, el, part=True)
        p_layout = ms.P.element.layout(mesh)
        if ms.P.n != p_layout.n_dofs:
            raise SolverError("solver.method: petsc: the pressure DoFs are not the pressure element's (internal error)")
        return el, layout, ms, p_layout

    el, layout, ms, p_layout = on_every_rank(comm, system)
    num_u, num_p = DofNumbering(comm, part, layout), DofNumbering(comm, part, p_layout)
    ucol, pcol, start, N = _combined(comm, num_u, num_p, c)
    rows_u = (num_u.owned[:, None] * c + np.arange(c)).ravel()
    rows_p = num_p.owned
    nu, npr = len(rows_u), len(rows_p)
    BTr = sp.csr_matrix(ms.B).T.tocsr()[rows_u]  # the divergence moments of the own displacements
    own_idx = start + np.arange(nu + npr)
    # the pressure diagonal is stored also where C = 0 (λ = inf): a pinned pressure row needs it
    diagonal = (np.zeros(npr), nu + np.arange(npr), own_idx[nu:])
    A_rows = _rows(ms.A, rows_u, ucol)
    Kr = _csr([A_rows, _rows(BTr, np.arange(nu), pcol), _rows(ms.B, rows_p, ucol, nu),
               _rows(-ms.C, rows_p, pcol, nu), diagonal], nu + npr, N)
    schur = (0.5 / ms.mu + ms.inv_lam) * sp.csr_matrix(ms.Mp).diagonal()[rows_p]
    Pr = _csr([A_rows, (schur, nu + np.arange(npr), own_idx[nu:])], nu + npr, N)
    fixed = ms.fixed[rows_u]
    n_fixed = comm.allreduce(int(fixed.sum()))
    if n_fixed == 0:
        raise SolverError("the system is singular: no displacement DoF has a Dirichlet condition, so the solution is "
                          "fixed only up to a rigid motion. Add a Dirichlet boundary part.")
    # a constant pressure does no work when every free displacement's divergence moments sum
    # to zero (the whole boundary clamped): with λ = inf it is then pinned, as the serial path
    moments = np.asarray(BTr.sum(axis=1)).ravel()
    w = np.abs(moments)[~fixed]
    col = np.asarray(abs(BTr).sum(axis=1)).ravel()[~fixed]
    col_max = comm.allreduce(float(col.max(initial=0.0)), op=MPI.MAX)
    pinned = ms.inv_lam == 0.0 and comm.allreduce(int(np.any(w > 1e-10 * max(col_max, 1e-300)))) == 0
    rhs = np.concatenate([ms.b[rows_u], ms.g0[rows_p]])
    if pinned:  # the boundary data must keep the volume: Σ g = Σ g0 − Σ_fixed u_D · (column sums of B)
        ud = ms.u[rows_u][fixed]
        flux, total = comm.allreduce(np.array([ms.g0[rows_p].sum() - ud @ moments[fixed],
                                               np.abs(ms.g0[rows_p]).sum() + np.abs(ud).sum()]))
        m1 = comm.allreduce(float(np.asarray(sp.csr_matrix(ms.Mp)[rows_p].sum()).ravel()[0]))
        if abs(flux) > 1e-9 * max(total, 1e-300) and abs(flux) > 1e-12 * m1:
            raise SolverError(f"the prescribed displacements change the volume of the incompressible body (∫ u·n = "
                              f"{-flux:.3g} over the boundary): no solution with nu = 0.5")
    timings = {"assembly": time.perf_counter() - t0}
    t1 = time.perf_counter()
    K, Pm = aij(PETSc, comm, Kr, nu + npr), aij(PETSc, comm, Pr, nu + npr)
    bvec, x = K.createVecLeft(), K.createVecRight()
    bvec.setArray(rhs)
    x.setArray(np.concatenate([np.where(fixed, ms.u[rows_u], 0.0), np.zeros(npr)]))
    zero = list(start + np.flatnonzero(fixed))
    if pinned and rank == 0 and npr:
        zero.append(start + nu)  # this rank's first pressure DoF: global pressure DoF 0
    zero = np.array(zero, dtype=PETSc.IntType)
    K.zeroRowsColumns(zero, diag=1.0, x=x, b=bvec)
    Pm.zeroRowsColumns(zero, diag=1.0)
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(K, Pm)
    ksp.setType("minres")
    ksp.setTolerances(rtol=settings.tol, atol=0.0, max_it=settings.max_it)
    pc = ksp.getPC()
    pc.setType("fieldsplit")
    is_u = PETSc.IS().createGeneral(own_idx[:nu].astype(PETSc.IntType), comm=comm)
    is_p = PETSc.IS().createGeneral(own_idx[nu:].astype(PETSc.IntType), comm=comm)
    pc.setFieldSplitIS(("u", is_u), ("p", is_p))
    pc.setFieldSplitType(PETSc.PC.CompositeType.ADDITIVE)
    inserted = set_options(PETSc, ksp, settings.options, example="-fieldsplit_u_pc_type hypre")
    pc.setUp()
    ksp_u, ksp_p = pc.getFieldSplitSubKSP()
    ksp_u.setType("preonly")
    ksp_p.setType("preonly")
    ksp_p.getPC().setType("jacobi")
    near = problem.near_null(mesh, layout.positions, np.arange(layout.n_dofs * c))
    Au = ksp_u.getOperators()[1]
    pc_type = concrete_pc(settings.pc)
    coarse = coarse_space(comm, part, layout, num_u, c, near) if pc_type == "gamg" else None
    if coarse is not None:  # quadratic displacements: p-multigrid, GAMG on the vertex space
        p_multigrid(PETSc, MPI, comm, ksp_u.getPC(), Au, coarse)
    else:
        try:
            ksp_u.getPC().setType(pc_type)
        except PETSc.Error:
            raise SolverError(f"solver.pc: PETSc has no preconditioner {pc_type!r} (e.g. gamg, hypre)") from None
        # the rigid-body modes on the displacement block, for GAMG
        set_near_null_space(PETSc, MPI, comm, Au, None if near is None else np.asarray(near)[rows_u])
    sol = x.duplicate()
    try:
        ksp.solve(bvec, sol)
    except PETSc.Error as exc:
        raise SolverError(f"PETSc minres/fieldsplit failed ({exc}); check solver.petsc_options") from None
    finally:
        for key in inserted:
            PETSc.Options().delValue(key)
    reason, its = ksp.getConvergedReason(), ksp.getIterationNumber()
    if reason < 0:
        raise SolverError(f"PETSc minres/fieldsplit did not converge (reason {reason} after {its} iterations, rtol "
                          f"{settings.tol:g}): the pressure may have spurious modes (docs/locking.md); try other "
                          "solver settings")
    r = bvec.duplicate()
    K.mult(sol, r)
    r.aypx(-1.0, bvec)
    residual = r.norm() / max(bvec.norm(), 1e-300)
    values = sol.getArray().copy()
    for obj in (ksp, K, Pm, bvec, x, sol, r, is_u, is_p):
        obj.destroy()
    own_u, own_p = values[:nu].reshape(-1, c), values[nu:]
    Mp_rows = sp.csr_matrix(ms.Mp)[rows_p]
    m1 = np.asarray(Mp_rows.sum(axis=1)).ravel()
    p_exact = problem.pressure_of_exact(mesh)
    p_nodal = None if p_exact is None else ex.evaluate(p_exact, ms.P.positions, key="exact_pressure")
    if pinned:  # the mean of the exact pressure, else zero
        sw, sp_, se = comm.allreduce(np.array([m1.sum(), m1 @ own_p,
                                               0.0 if p_nodal is None else m1 @ p_nodal[rows_p]]))
        own_p = own_p + (se - sp_) / sw
    U = num_u.all_values(comm, own_u)
    pressure = num_p.all_values(comm, own_p)
    timings["solve"] = time.perf_counter() - t1
    u_pc = "p-multigrid(gamg)" if coarse is not None else pc_type
    out = Solution(U, N, layout.positions, timings=timings, solver=f"petsc minres/fieldsplit ({u_pc}, jacobi) "
                   f"(u-p) on {size} rank{'s' if size > 1 else ''}", n_dirichlet=n_fixed,
                   info={"iterations": int(its), "residual": float(residual), "pressure": pressure,
                         "pressure_space": ms.P, "pressure_dofs": num_p.n_total, "ranks": size,
                         "h": mean_edge_length(comm, part), "layout": layout, "numbering": num_u})
    if ms.red is not None:
        out.info["bubbles"] = ms.red.bubbles(U.reshape(-1), pressure).reshape(-1, c)
    if problem.exact is not None:
        t2 = time.perf_counter()
        e = pressure - p_nodal
        ep = max(comm.allreduce(float(e[rows_p] @ (Mp_rows @ e))), 0.0)
        out.exact, out.errors = part_errors(comm, problem, part, element, el, layout, num_u, U, pressure_error=0.0)
        if "energy" in out.errors:  # the u–p energy: the deviatoric part and ‖p − p_h‖²/λ
            out.errors["energy"] = float(np.sqrt(out.errors["energy"] ** 2 + ep * ms.inv_lam))
        out.errors["pressure_l2"] = float(np.sqrt(ep))
        timings["errors"] = time.perf_counter() - t2
    return out
