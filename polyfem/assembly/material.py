"""The linear elastic law: the Lamé parameters of (E, ν) or (λ, μ) in plane strain,
plane stress or 3D."""

from __future__ import annotations

from polyfem.errors import ElementError


PLANES = ("strain", "stress")


MATERIAL_KEYS = ("E", "nu", "lmbda", "mu", "plane")


def lame_parameters(E=None, nu=None, lmbda=None, mu=None, plane=None, dim=3,
                    incompressible: bool = False) -> tuple[float, float]:
    """Lamé (λ, μ) of the law used on a ``dim``-dimensional mesh.

    λ = Eν/((1+ν)(1−2ν)), μ = E/(2(1+ν)) (or λ, μ given directly). In 2D, ``plane`` is
    "strain" (the default: ε_zz = 0, the 3D law) or "stress" (σ_zz = 0), which is plane
    strain with λ replaced by λ* = 2λμ/(λ + 2μ) = Eν/(1 − ν²) (e.g. Sadd, Elasticity, §7.3);
    plane stress also allows ν = 1/2. ``plane`` on a 3D mesh is an error. With
    ``incompressible`` (a mixed formulation) ν = 1/2 gives λ = inf.
    """
    if plane is not None and plane not in PLANES:
        raise ElementError(f"material: plane must be 'strain' or 'stress', got {plane!r}")
    if plane is not None and dim == 3:
        raise ElementError(f"material: plane: {plane} applies to 2D meshes; a volume mesh uses the 3D law")
    stress = plane == "stress" and dim == 2
    if lmbda is not None or mu is not None:
        if lmbda is None or mu is None or E is not None or nu is not None:
            raise ElementError("material: give either E and nu or lmbda and mu")
        lam, mu_ = float(lmbda), float(mu)
        if mu_ <= 0:
            raise ElementError(f"material: the shear modulus mu must be positive, got {mu_}")
        return (2 * lam * mu_ / (lam + 2 * mu_) if stress else lam), mu_
    if E is None or nu is None:
        raise ElementError("material: elasticity needs E and nu (or lmbda and mu)")
    E, nu = float(E), float(nu)
    if E <= 0:
        raise ElementError(f"material: Young's modulus E must be positive, got {E}")
    if not -1.0 < nu < 0.5 and not ((stress or incompressible) and nu == 0.5):
        raise ElementError(f"material: Poisson's ratio nu must lie in (-1, 0.5), got {nu}"
                           + ("" if stress else " (nu = 0.5 needs plane stress or formulation: mixed)"))
    if stress:
        return E * nu / (1 - nu**2), E / (2 * (1 + nu))
    if nu == 0.5:
        return float("inf"), E / 3
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def law_name(dim: int, plane=None) -> str:
    """'plane strain', 'plane stress' or '3D': the law :func:`lame_parameters` uses."""
    return "3D" if dim == 3 else f"plane {plane or 'strain'}"
