"""Distributed eigenproblems on SLEPc (slepc4py): ``problem: eigen`` with ``solver: {method:
petsc}``, run as ``mpirun -n N polyfem run CASE.yaml``.

The smallest eigenpairs of K x = λ M x (Hernandez, Roman & Vidal 2005, "SLEPc: A scalable
and flexible toolkit for the solution of eigenvalue problems", ACM TOMS 31): each rank
assembles the rows of its own DoFs of K and M on its part (the halo makes them the rows
of the whole mesh, as for the linear problems of :mod:`polyfem.problems.distributed`), the
Dirichlet DoFs are removed by taking the sub-matrices of the free ones, and Krylov–Schur
runs on the spectral transformation (K − σM)⁻¹ M with σ just below zero, as the serial path
(ARPACK in shift-invert mode) does; its inner solves are CG with GAMG (``solver.ksp``,
``solver.pc``) to a tolerance well below the eigensolver's, since an inexact inner solve
would limit the accuracy of the eigenpairs. ``solver.petsc_options`` reach the EPS (``-eps_*``,
``-st_*``).
"""

from __future__ import annotations

import time

import numpy as np

from polyfem.assembly import mass, stiffness
from polyfem.errors import SolverError
from polyfem.mesh.distribute import on_every_rank
from polyfem.problems.base import Solution
from polyfem.problems.distributed import (MPI_EXTRA, DofNumbering, PetscSettings, aij, concrete_pc, mean_edge_length,
                                          owned_rows, part_layout, petsc, set_options, world)
from polyfem.problems.eigen import BALL_TOL, SPHERE_TOL, Eigen, ball_radii


def slepc():
    """The slepc4py SLEPc module, or a SolverError naming the extra that installs it."""
    try:
        from slepc4py import SLEPc
    except ImportError:
        raise SolverError(f"problem eigen with solver.method: petsc needs slepc4py: {MPI_EXTRA}") from None
    return SLEPc


def eigen_part(problem: Eigen, part, element, settings: PetscSettings, comm=None) -> Solution:
    """The smallest ``problem.n_eigen`` eigenpairs on a distributed mesh: every rank of
    ``comm`` (default MPI.COMM_WORLD) calls it with its
    :class:`~polyfem.mesh.partition.MeshPart`.

    Returns
    -------
    Solution
        ``info["eigenvalues"]`` (ascending, on every rank), ``info["eigenvectors"]``
        (n_part_dofs, k) at every DoF of this rank's part (halo included; M-normalized, 0
        at Dirichlet DoFs), the analytic spectrum and its errors where the mesh is the unit
        sphere or ball (:meth:`Eigen.compare`); ``u`` the first mode.
    """
    PETSc, MPI = petsc()
    SLEPc = slepc()
    comm = world(comm, part)
    size = comm.Get_size()
    t0 = time.perf_counter()
    mesh = part.mesh

    def operators():
        el, layout = part_layout(part, element)
        return el, layout, stiffness(mesh, el), mass(mesh, el, lumped=problem.mass_kind == "lumped" and el.lumped_loads)

    el, layout, K, M = on_every_rank(comm, operators)
    numbering = DofNumbering(comm, part, layout)
    N, own = numbering.n_total, numbering.owned
    Kr, Mr = owned_rows(K, numbering, 1, N), owned_rows(M, numbering, 1, N)
    # the boundary flags of a rank's own DoFs are exact on its part: every cell at them is in it
    fixed = np.isin(own, layout.boundary_dofs(mesh)) if problem.dirichlet else np.zeros(len(own), dtype=bool)
    n_fixed = comm.allreduce(int(fixed.sum()))
    if problem.dirichlet and n_fixed == 0:
        raise SolverError("boundary.dirichlet: the mesh has no boundary (closed surface); use dirichlet: none")
    d = Mr.diagonal(numbering.start)
    bad = comm.allgather(int(numbering.start + np.flatnonzero(d <= 0)[0]) if (d <= 0).any() else -1)
    if max(bad) >= 0:
        raise SolverError(f"the {problem.mass_kind} mass of element {el.name!r} is not positive definite (entry "
                          f"{max(bad)} is not positive; negative virtual-vertex weights can do this): use another "
                          "virtual_vertex or mass: consistent")
    n_free = N - n_fixed
    k = min(problem.n_eigen, n_free - 1)
    if k < 1:
        raise SolverError("the mesh has too few DoFs for an eigenproblem")
    A, B = aij(PETSc, comm, Kr, len(own)), aij(PETSc, comm, Mr, len(own))
    free = PETSc.IS().createGeneral((numbering.start + np.flatnonzero(~fixed)).astype(PETSc.IntType), comm=comm)
    if n_fixed:
        A, B = A.createSubMatrix(free, free), B.createSubMatrix(free, free)
    # σ just below zero: K is singular on closed surfaces and with Neumann boundaries
    dk, dm, n = comm.allreduce(np.array([np.abs(Kr.diagonal(numbering.start)).sum(), np.abs(d).sum(), len(own)]))
    shift = -1e-3 * (dk / n) / (dm / n)
    timings = {"assembly": time.perf_counter() - t0}
    t1 = time.perf_counter()
    eps = SLEPc.EPS().create(comm)
    eps.setOperators(A, B)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    # a few more than asked, as the serial path: the sphere's eigenvalues come in clusters of
    # 2l+1 and a cluster at the cut must not lose a member
    kk = min(n_free - 1, k + 8)
    eps.setDimensions(nev=kk, ncv=min(n_free, max(2 * kk + 1, 5 * k)))
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
    eps.setTarget(shift)
    eps.setTolerances(tol=max(settings.tol, 1e-12), max_it=settings.max_it)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    st.setMatStructure(PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
    inner = st.getKSP()
    try:
        inner.setType(settings.ksp)
        inner.getPC().setType(concrete_pc(settings.pc))
    except PETSc.Error:
        raise SolverError(f"solver.ksp/pc: PETSc has no {settings.ksp!r}/{settings.pc!r} for the inner solves "
                          "(e.g. cg/gamg)") from None
    inner.setTolerances(rtol=min(1e-3 * settings.tol, 1e-12), atol=0.0, max_it=settings.max_it)
    inserted = set_options(PETSc, eps, settings.options, example="-eps_type krylovschur -st_ksp_type cg")
    try:
        eps.solve()
    except PETSc.Error as exc:
        raise SolverError(f"SLEPc {eps.getType()} failed ({exc}); check solver.petsc_options") from None
    finally:
        for key in inserted:
            PETSc.Options().delValue(key)
    nconv = eps.getConverged()
    if nconv < k:
        raise SolverError(f"SLEPc {eps.getType()}: {nconv} of {k} eigenpairs converged (tol {settings.tol:g}); "
                          "raise solver.tol or n_eigen")
    x = A.createVecRight()
    pairs = []
    for i in range(nconv):
        lam = eps.getEigenpair(i, x).real
        pairs.append((lam, x.getArray().copy()))
    pairs.sort(key=lambda p: p[0])
    vals = np.array([p[0] for p in pairs[:k]])
    vecs = np.zeros((len(own), k))
    vecs[~fixed] = np.column_stack([p[1] for p in pairs[:k]])
    solver = f"slepc {eps.getType()}/{st.getType()} ({inner.getType()}/{inner.getPC().getType()}) on {size} " \
             f"rank{'s' if size > 1 else ''}"
    for obj in (eps, A, B, x, free):
        obj.destroy()
    modes = numbering.all_values(comm, vecs)
    timings["solve"] = time.perf_counter() - t1
    sol = Solution(modes[:, 0], N, layout.positions, timings=timings, solver=solver, n_dirichlet=n_fixed,
                   info={"eigenvalues": vals.tolist(), "eigenvectors": modes, "ranks": size,
                         "h": mean_edge_length(comm, part), "layout": layout, "numbering": numbering})
    sphere, ball = _unit_sphere_or_ball(comm, part)
    return problem.compare(sol, vals, sphere, problem.dirichlet and ball)


def _unit_sphere_or_ball(comm, part) -> tuple[bool, bool]:
    """(unit sphere, unit ball) as :func:`polyfem.problems.eigen.is_unit_sphere` and
    :func:`~polyfem.problems.eigen.is_unit_ball` of the whole mesh: from each rank's own
    vertices, whose boundary flags are exact on its part."""
    m = part.mesh
    mine = part.owner == part.rank
    boundary = m.is_boundary_vertex & mine
    r = np.linalg.norm(m.points, axis=1)
    off_sphere, n_boundary = comm.allreduce(np.array([int(not np.all(np.abs(r[mine] - 1) < SPHERE_TOL)),
                                                      int(boundary.sum())]))
    sphere = m.kind == "surface" and off_sphere == 0 and n_boundary == 0
    ball = m.kind == "volume" and ball_radii(np.concatenate(comm.allgather(r[boundary])), BALL_TOL)
    return bool(sphere), bool(ball)
