"""Per-polygon geometry shared by the polygon element families, batched by degree.

Virtual vertices (Bunge, Herholz, Kazhdan, Botsch 2020, "Polygon Laplacian made simple",
Sec. 3; Bunge et al. 2024, "Polygon Laplacian made robust") are affine combinations
p = Σ w_i x_i of a polygon's corners with Σ w_i = 1.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.simplex import triangle_gradients

# eigenvalue cut (relative) of the 3x3 pseudo-inverse in min_norm_affine_weights: it drops the
# normal of a face that is planar to round-off (eigenvalue ~1e-32) and keeps that of a face
# stored with 6-7 digits (~1e-14), as the reference's complete orthogonal decomposition does;
# anything from 3e-17 to 1e-14 reproduces its Voronoi-cube Franke errors within 0.02 %, 1e-12
# within 1 % (the operators are sensitive to these weights), 1e-20 keeps round-off and fails
PINV_RTOL = 1e-15


# polygons per chunk of the corner-major kernels: their (k, CHUNK) temporaries stay in the
# cache and are reused by the allocator instead of touching fresh pages (scripts/
# bench_operators.py measures 2048-8192 alike)
CHUNK = 4096


def chunks(m: int, size: int = CHUNK):
    """Slices covering range(m) in pieces of ``size``."""
    return [slice(s, min(s + size, m)) for s in range(0, m, size)] if m else []


def as3d(x: np.ndarray) -> np.ndarray:
    """(..., 2) -> (..., 3) with z = 0; 3D input unchanged."""
    if x.shape[-1] == 3:
        return x
    return np.concatenate([x, np.zeros(x.shape[:-1] + (1,))], axis=-1)


def area_minimizer_weights(x: np.ndarray) -> np.ndarray:
    """Affine weights of the point minimizing the sum of squared fan-triangle areas.

    The fan triangle (x_i, x_{i+1}, p) has vector area ½(c_i + [e_i]× p) with
    c_i = x_i × x_{i+1}, e_i = x_{i+1} − x_i, so the minimizer solves
    (Σ [e_i]×ᵀ[e_i]×) p = −Σ [e_i]×ᵀ c_i. Among the weights that give this p, the
    minimum-norm ones are returned (BHKB20, Sec. 3.1).

    Parameters
    ----------
    x : (m, k, D) polygon corners

    Returns
    -------
    (m, k) weights summing to 1
    """
    m, k, _ = x.shape
    if x.shape[2] == 2:
        return _area_minimizer_weights_2d(x)
    X = as3d(x)
    X = X - X.mean(axis=1, keepdims=True)  # translation invariant; better conditioned
    e = np.roll(X, -1, axis=1) - X
    c = np.cross(X, np.roll(X, -1, axis=1))
    # [e]×ᵀ[e]× = |e|² I − e eᵀ ; [e]×ᵀ c = c × e
    ee = np.einsum("mki,mkj->mij", e, e)
    Q = np.einsum("mk,ij->mij", (e * e).sum(axis=2), np.eye(3)) - ee
    rhs = -np.cross(c, e).sum(axis=1)
    p = np.linalg.solve(Q, rhs[..., None])[..., 0]
    return min_norm_affine_weights(X, p)


def corner_major(x: np.ndarray) -> list[np.ndarray]:
    """(m, k, D) corners -> D contiguous (k, m) arrays, one per coordinate.

    The polygon kernels work corner-major: numpy reduces and shifts (k, m) arrays along the
    short axis 0 with whole-row operations, much faster than along axis 1 of (m, k)."""
    return [np.ascontiguousarray(x[:, :, c].T) for c in range(x.shape[2])]


def nxt(a: np.ndarray) -> np.ndarray:
    """Corner-major shift: row i of the result is row i + 1 (cyclic)."""
    return np.concatenate([a[1:], a[:1]])


def prv(a: np.ndarray) -> np.ndarray:
    """Corner-major shift: row i of the result is row i − 1 (cyclic)."""
    return np.concatenate([a[-1:], a[:-1]])


def fan_cotan_halves(cs: list[np.ndarray], w: np.ndarray):
    """The cotangent terms of the fan (x_i, x_{i+1}, p), p = Σ w_j x_j, corner-major.

    With e_a = x_i − p, e_b = x_{i+1} − p and A the area of fan triangle i, returns
    h0, h1, h2 (k, m): halves of the cotangents at p, x_{i+1}, x_i (c0 = e_a·e_b / 2A,
    c1 = (|e_b|² − e_a·e_b) / 2A, c2 = (|e_a|² − e_a·e_b) / 2A), and g (k, m) with
    Pᵀ K_fan P = T + g wᵀ + w gᵀ, T the cyclic edge part (BHKB20, Sec. 3)."""
    ea = [c - (w * c).sum(axis=0) for c in cs]
    eb = [nxt(e) for e in ea]
    dot = sum(a * b for a, b in zip(ea, eb))
    aa = sum(a * a for a in ea)
    bb = nxt(aa)
    if len(cs) == 2:
        twice_area = np.abs(ea[0] * eb[1] - ea[1] * eb[0])
    else:
        cx = ea[1] * eb[2] - ea[2] * eb[1]
        cy = ea[2] * eb[0] - ea[0] * eb[2]
        cz = ea[0] * eb[1] - ea[1] * eb[0]
        twice_area = np.sqrt(cx * cx + cy * cy + cz * cz)
    inv = 0.5 / twice_area
    h0, h1, h2 = dot * inv, (bb - dot) * inv, (aa - dot) * inv
    g = -h1 - prv(h2) + 0.5 * (h1 + h2).sum(axis=0) * w  # corner i meets p in fan triangles i and i-1
    return h0, h1, h2, g


def signed_squares(vs: list[np.ndarray], signs: list[float]) -> np.ndarray:
    """(k, k, m) Σ_a s_a v_a v_aᵀ per polygon (v_a corner-major (k, m), s_a = ±1), row by
    row (a loop over the corner index, not the cells). Entries (i, j) and (j, i) sum the
    same products in the same order, so the blocks are exactly symmetric."""
    k, m = vs[0].shape
    K = np.zeros((k, k, m))
    tmp = np.empty((k, m))
    for i in range(k):
        for v, s in zip(vs, signs):
            np.multiply(v, v[i], out=tmp)
            if s > 0:
                K[i] += tmp
            else:
                K[i] -= tmp
    return K


def add_cyclic_laplacian(K: np.ndarray, lam) -> np.ndarray:
    """K += λ dᵀd in place for corner-major blocks K (k, k, m), d the cyclic coboundary
    ((d u)_i = u_{i+1} − u_i): 2λ on the diagonal, −λ between neighbouring corners."""
    k = K.shape[0]
    i = np.arange(k)
    j = (i + 1) % k
    K[i, i] += 2.0 * lam
    K[i, j] -= lam
    K[j, i] -= lam
    return K


def centred_corners(x: np.ndarray):
    """Corner-major coordinates of ``x`` (m, k, D) about the vertex mean: (list of D
    (k, m) arrays, (m, D) means). Centring keeps cross products of large coordinates exact."""
    cs = corner_major(x)
    means = [c.mean(axis=0) for c in cs]
    return [c - mu for c, mu in zip(cs, means)], np.stack(means, axis=1)


def vector_area_cm(cs: list[np.ndarray]):
    """Vector area ½ Σ x_i × x_{i+1} of centred corner-major corners: (3 (m,) components)."""
    if len(cs) == 2:
        x, y = cs
        z = 0.5 * (x * nxt(y) - y * nxt(x)).sum(axis=0)
        return [np.zeros_like(z), np.zeros_like(z), z]
    x, y, z = cs
    x1, y1, z1 = nxt(x), nxt(y), nxt(z)
    return [0.5 * (y * z1 - z * y1).sum(0), 0.5 * (z * x1 - x * z1).sum(0), 0.5 * (x * y1 - y * x1).sum(0)]


def polygon_areas(x: np.ndarray) -> np.ndarray:
    """(m,) |a_f| of polygons ``x`` (m, k, D), a_f the vector area (non-planar polygons too)."""
    a = vector_area_cm(centred_corners(x)[0])
    return np.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)


def _area_minimizer_weights_2d(x: np.ndarray) -> np.ndarray:
    """The planar case in closed form: the fan areas are ½(c_i + r_i·p) with
    r_i = (−e_y, e_x); (Σ r rᵀ) p = −Σ r c is 2x2, and with centred corners A Aᵀ of the
    minimum-norm problem is block diagonal (2x2 and k). Computed corner-major, in chunks."""
    m, k, _ = x.shape
    out = np.empty((m, k))
    for s in chunks(m):
        X, Y = corner_major(x[s])
        X -= X.mean(axis=0)
        Y -= Y.mean(axis=0)
        X1, Y1 = nxt(X), nxt(Y)
        c = X * Y1 - Y * X1
        rx, ry = Y - Y1, X1 - X
        a, b, d = (rx * rx).sum(0), (rx * ry).sum(0), (ry * ry).sum(0)
        fx, fy = -(rx * c).sum(0), -(ry * c).sum(0)
        det = a * d - b * b
        px, py = (d * fx - b * fy) / det, (a * fy - b * fx) / det
        sxx, sxy, syy = (X * X).sum(0), (X * Y).sum(0), (Y * Y).sum(0)
        det2 = sxx * syy - sxy * sxy
        y0, y1 = (syy * px - sxy * py) / det2, (sxx * py - sxy * px) / det2
        o = out[s].T  # written in place through the transposed view: no (k, m) copy
        np.multiply(X, y0, out=o)
        o += Y * y1
        o += 1.0 / k
    return out


def min_norm_affine_weights(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Minimum-norm w with Σ w_i x_i = p and Σ w_i = 1 (X (m, k, 3) centred, p (m, 3)).

    w = Aᵀ (A Aᵀ)⁺ b with A = [Xᵀ; 1ᵀ]; as the corners are centred, A Aᵀ is block diagonal,
    diag(XᵀX, k), so w = X (XᵀX)⁺ p + 1/k: a 3x3 pseudo-inverse per polygon (eigen-
    decomposition; exactly planar polygons in 3D have rank 2); planar meshes (z = 0) take
    a 2x2 solve.
    """
    m, k, _ = X.shape
    planar = not np.any(X[..., 2])
    Y = X[..., :2] if planar else X
    q = p[:, : Y.shape[2]]
    G = np.einsum("mki,mkj->mij", Y, Y)
    if planar:
        y = np.linalg.solve(G, q[..., None])[..., 0]
    else:
        lam, V = np.linalg.eigh(G)
        keep = lam > PINV_RTOL * lam[:, -1:]
        inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
        y = np.einsum("mij,mj,mkj,mk->mi", V, inv, V, q)
    return np.einsum("mki,mi->mk", Y, y) + 1.0 / k


def centroid_weights(x: np.ndarray) -> np.ndarray:
    """Weights 1/k: the virtual vertex is the mean of the corners."""
    m, k, _ = x.shape
    return np.full((m, k), 1.0 / k)


def fan_triangles(x: np.ndarray, w: np.ndarray):
    """The fan triangles (x_i, x_{i+1}, p), p = Σ w_j x_j, of polygons ``x`` (m, k, D).

    Returns
    -------
    tri : (m, k, 3, D); grad : (m, k, D, 3) barycentric gradients (in each triangle's plane);
    area : (m, k)
    """
    m, k, d = x.shape
    p = np.einsum("mk,mkd->md", w, x)
    tri = np.stack([x, np.roll(x, -1, axis=1), np.broadcast_to(p[:, None, :], x.shape)], axis=2)
    g, area = triangle_gradients(tri.reshape(m * k, 3, d))
    return tri, g.reshape(m, k, d, 3), area.reshape(m, k)


def fan_gradients(x: np.ndarray, w: np.ndarray):
    """P1 gradients on the fan triangles (x_i, x_{i+1}, p), p = Σ w_j x_j, expressed in the
    polygon's corner values through the prolongation (BHKB20, Eq. 5).

    Returns ``grad`` (m, k, D, k): gradient on fan triangle i of corner basis j; ``area``
    (m, k) fan triangle areas; ``p`` (m, D) virtual vertices.
    """
    m, k, d = x.shape
    tri, g, area = fan_triangles(x, w)
    p = tri[:, 0, 2]
    # prolongation: corner i -> e_i, corner i+1 -> e_{i+1}, virtual -> w
    eye = np.eye(k)
    P0 = np.broadcast_to(eye, (m, k, k))
    P1 = np.broadcast_to(np.roll(eye, -1, axis=0), (m, k, k))
    grad = (g[..., 0, None] * P0[:, :, None, :] + g[..., 1, None] * P1[:, :, None, :]
            + g[..., 2, None] * w[:, None, None, :])
    return grad, area, p


def polygon_frame(x: np.ndarray):
    """Vector area, unit normal and an orthonormal in-plane frame of polygons.

    Parameters
    ----------
    x : (m, k, D) corners (D = 2 is embedded at z = 0)

    Returns
    -------
    X : (m, k, 3) corners in 3D; a : (m, 3) vector areas ½ Σ x_i × x_{i+1};
    area : (m,) |a|; n : (m, 3) unit normals; t1, t2 : (m, 3) in-plane frame (t1 × t2 = n)
    """
    X = as3d(x)
    c = X.mean(axis=1, keepdims=True)
    a = 0.5 * np.cross(X - c, np.roll(X, -1, axis=1) - c).sum(axis=1)
    area = np.linalg.norm(a, axis=1)
    n = a / area[:, None]
    # t1: the first edge direction projected into the plane (well defined for valid faces)
    e0 = X[:, 1] - X[:, 0]
    t1 = e0 - np.einsum("md,md->m", e0, n)[:, None] * n
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return X, a, area, n, t1, t2


def ambient(v3: np.ndarray, dim: int) -> np.ndarray:
    """Vectors computed in 3D back to the mesh's ambient dimension (drop z for planar meshes)."""
    return v3 if dim == 3 else v3[..., :2, :] if v3.ndim >= 3 and v3.shape[-2] == 3 else v3[..., :2]


def diagonal_polygon_mass(area: np.ndarray, k: int) -> np.ndarray:
    """(m, k) the diagonal polygon mass of AW11/dGBD20: each corner gets |a_f| / k."""
    return np.repeat(area[:, None] / k, k, axis=1)


def corner_fans(mesh) -> np.ndarray:
    """(t, 3) triangles of every face's fan about its first corner."""
    out = []
    for k, (_, block) in mesh.faces.groups().items():
        j = np.arange(1, k - 1)
        out.append(np.stack([np.repeat(block[:, 0], k - 2), block[:, j].ravel(), block[:, j + 1].ravel()], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 3), dtype=np.int64)


def vertex_areas(mesh) -> np.ndarray:
    """(n,) a third of the area of every triangle of each face's fan, per corner; a
    polygon's area split equally among its corners."""
    n = mesh.n_vertices
    out = np.zeros(n)
    for k, (rows, block) in mesh.faces.groups().items():
        a = polygon_areas(np.take(mesh.points, block, axis=0))
        out += np.bincount(block.ravel(), np.repeat(a / k, k), minlength=n)
    return out


def corner_fan_faces(mesh) -> np.ndarray:
    """(t,) the face of every triangle of :func:`corner_fans`, in its order."""
    out = [np.repeat(rows, k - 2) for k, (rows, _) in mesh.faces.groups().items()]
    return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def corner_angles(mesh):
    """Every face corner: (a, b, p, angle) with a the corner's vertex, b the next and p the
    previous vertex of its face, and the angle at a between the edges (a, b) and (a, p),
    aligned with ``mesh.faces.values``."""
    f = mesh.faces
    X = mesh.points
    a, b, p = f.values, f.values[f.next_index], f.values[f.prev_index]
    u, v = X[b] - X[a], X[p] - X[a]
    cos = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return a, b, p, np.arccos(np.clip(cos, -1.0, 1.0))
