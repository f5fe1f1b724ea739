"""Small dense linear algebra on lists of lists, standard library only (no numpy inside an FMU).

A matrix is a sequence of rows, a vector a sequence of floats; every function returns new lists.
Errors are :class:`ValueError` naming the problem (shapes, symmetry, definiteness, a non-finite value).
"""
import math

from fmu_common.traceable import choose, first, primitive, subroutine, traced

__all__ = ["left_sum", "transpose", "matvec", "matmul", "identity", "cholesky", "cholesky_solve", "solve_spd",
           "inverse_spd", "symmetric_eigenvalues", "spectral_norm"]

_SYMMETRY_TOLERANCE = 1e-10   # relative to the largest entry


def left_sum(values):
    """``values`` added one by one from the left, ``((0 + v0) + v1) + ...``: what ``sum()`` of floats is up
    to Python 3.11, on every version (3.12's ``sum()`` of floats is compensated: other last bits, and the
    native tracer refuses it). The models' sums are this, so that an FMU computes the same on every
    Python and its native twin (one addition per term, in this order) equals it."""
    total = 0
    for value in values:
        total = total + value
    return total


def _shape(a, what="matrix"):
    """Rows and columns of ``a``, checking that every row has the same length."""
    try:
        rows = len(a)
    except TypeError:
        raise ValueError(f"{what} must be a sequence of rows, got {type(a).__name__}") from None
    if rows == 0:
        raise ValueError(f"{what} is empty")
    cols = len(a[0])
    for i, row in enumerate(a):
        if len(row) != cols:
            raise ValueError(f"{what} is ragged: row 0 has {cols} entries, row {i} has {len(row)}")
    if cols == 0:
        raise ValueError(f"{what} has empty rows")
    return rows, cols


def _square(a, what="matrix"):
    rows, cols = _shape(a, what)
    if rows != cols:
        raise ValueError(f"{what} is not square: {rows} x {cols}")
    _finite(a, what)
    return rows


def _finite(a, what):
    # the first entry that is not finite (x - x is not 0 for inf and nan): one check, not one per entry
    bad, (i, j, x) = first((x - x != 0.0 for row in a for x in row),
                           ((i, j, x) for i, row in enumerate(a) for j, x in enumerate(row)))
    if bad:
        raise ValueError(f"{what} has a non-finite entry {x!r} at ({i}, {j})")


def _symmetric(a, what="matrix"):
    n = _square(a, what)
    scale = max(abs(x) for row in a for x in row)
    pairs = [(i, j) for i in range(n) for j in range(i)]
    if pairs:
        bad, (i, j, x, y) = first((abs(a[i][j] - a[j][i]) > _SYMMETRY_TOLERANCE * scale for i, j in pairs),
                                  ((i, j, a[i][j], a[j][i]) for i, j in pairs))
        if bad:
            raise ValueError(f"{what} is not symmetric: entry ({i}, {j}) = {x!r} but ({j}, {i}) = {y!r}")
    return n


def transpose(a):
    """The transpose ``a^T`` of a matrix."""
    _shape(a)
    return [list(col) for col in zip(*a)]


def matvec(a, x):
    """The matrix-vector product ``a @ x``."""
    _, cols = _shape(a)
    if len(x) != cols:
        raise ValueError(f"matvec: matrix has {cols} columns but the vector has {len(x)} entries")
    return [left_sum(aij * xj for aij, xj in zip(row, x)) for row in a]


def matmul(a, b):
    """The matrix product ``a @ b``."""
    _, inner = _shape(a, "left matrix")
    rows_b, _ = _shape(b, "right matrix")
    if inner != rows_b:
        raise ValueError(f"matmul: left matrix has {inner} columns but the right matrix has {rows_b} rows")
    bt = list(zip(*b))
    return [[left_sum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def identity(n):
    """The n x n identity."""
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def cholesky(a):
    """The lower-triangular ``L`` (positive diagonal, zeros above it) with ``a = L L^T``, for a symmetric
    positive definite ``a``.  Raises ValueError if ``a`` is not square, not symmetric (relative
    tolerance 1e-10), has a non-finite entry, or is not positive definite (a pivot <= 0)."""
    n = _symmetric(a)
    low = [[0.0] * n for _ in range(n)]
    for j in range(n):
        row_j = low[j]
        pivot = a[j][j] - left_sum(x * x for x in row_j[:j])
        if not pivot > 0.0:
            raise ValueError(f"matrix is not positive definite: pivot {j} of the Cholesky factorisation is"
                             f" {pivot!r} (must be > 0)")
        d = math.sqrt(pivot)
        row_j[j] = d
        for i in range(j + 1, n):
            row_i = low[i]
            row_i[j] = (a[i][j] - left_sum(x * y for x, y in zip(row_i[:j], row_j[:j]))) / d
    return low


def cholesky_solve(low, b):
    """The ``x`` of ``L L^T x = b``, ``L`` the factor from :func:`cholesky`."""
    n = _square(low, "Cholesky factor")
    if len(b) != n:
        raise ValueError(f"cholesky_solve: factor is {n} x {n} but the right-hand side has {len(b)} entries")
    y = [0.0] * n
    for i in range(n):
        row = low[i]
        y[i] = (b[i] - left_sum(row[k] * y[k] for k in range(i))) / row[i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        x[i] = (y[i] - left_sum(low[k][i] * x[k] for k in range(i + 1, n))) / low[i][i]
    return x


def solve_spd(a, b):
    """The ``x`` of ``a x = b``, ``a`` symmetric positive definite (by Cholesky); raises ValueError as
    :func:`cholesky`, or if ``b`` has the wrong length."""
    return cholesky_solve(cholesky(a), b)


@subroutine
def inverse_spd(a):
    """``a^-1`` (exactly symmetric) of a symmetric positive definite ``a``; raises ValueError as :func:`cholesky`."""
    low = cholesky(a)
    n = len(low)
    # W = L^-1 (lower triangular), then a^-1 = W^T W.
    w = [[0.0] * n for _ in range(n)]
    for j in range(n):
        w[j][j] = 1.0 / low[j][j]
        for i in range(j + 1, n):
            w[i][j] = -left_sum(low[i][k] * w[k][j] for k in range(j, i)) / low[i][i]
    inv = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = left_sum(w[k][i] * w[k][j] for k in range(i, n))
            inv[i][j] = s
            inv[j][i] = s
    return inv


@subroutine
def symmetric_eigenvalues(a, max_sweeps=60):
    """The eigenvalues, in ascending order, of a real symmetric matrix, by the cyclic Jacobi method.

    Accurate to about 1e-14 relative to the largest (rotations until every off-diagonal entry is
    below 1e-17 of its diagonal entries' geometric mean, or of the norm; 6-10 sweeps for n <= 10,
    at most ``max_sweeps``).  Raises ValueError if not square, not symmetric (1e-10), or not finite.
    """
    n = _symmetric(a)
    m = [[0.5 * (a[i][j] + a[j][i]) for j in range(n)] for i in range(n)]
    norm = math.sqrt(left_sum(x * x for row in m for x in row))
    if not traced(norm) and norm == 0.0:
        return [0.0] * n
    tiny = 1e-300 + norm * 1e-17
    *values, converged = jacobi_eigenvalues(m, tiny, max_sweeps)
    if traced(norm):    # a select, not a fork of the build: the zero matrix's sweeps rotate nothing (converged)
        values = [choose(norm == 0.0, lambda: 0.0, lambda v=v: v) for v in values]
    if not converged:
        raise ValueError(f"symmetric_eigenvalues: Jacobi did not converge in {max_sweeps} sweeps")
    return values


@primitive(lambda m, tiny, max_sweeps: len(m) + 1)
def jacobi_eigenvalues(m, tiny, max_sweeps):
    """The cyclic Jacobi sweeps of :func:`symmetric_eigenvalues` on the symmetric ``m`` (not changed):
    its eigenvalues in ascending order, then 1.0 if a sweep rotated nothing within ``max_sweeps``, else 0.0.

    Its stopping test depends on the data, so the native build calls this as the C runtime's
    ``rt_jacobi_eigenvalues`` (fmu_build/native/c/native_rt.c), which does these operations in this order.
    """
    n = len(m)
    m = [list(row) for row in m]
    for _ in range(max_sweeps):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = m[p][q]
                if apq == 0.0:
                    continue
                app, aqq = m[p][p], m[q][q]
                if abs(apq) <= 1e-17 * math.sqrt(abs(app * aqq)) or abs(apq) <= tiny:
                    m[p][q] = m[q][p] = 0.0
                    continue
                rotated = True
                theta = (aqq - app) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                tau = s / (1.0 + c)
                m[p][p] = app - t * apq
                m[q][q] = aqq + t * apq
                m[p][q] = m[q][p] = 0.0
                for r in range(n):
                    if r != p and r != q:
                        arp, arq = m[r][p], m[r][q]
                        m[r][p] = m[p][r] = arp - s * (arq + tau * arp)
                        m[r][q] = m[q][r] = arq + s * (arp - tau * arq)
        if not rotated:
            return sorted(m[i][i] for i in range(n)) + [1.0]
    return sorted(m[i][i] for i in range(n)) + [0.0]


def spectral_norm(a):
    """The spectral norm (largest singular value) of a matrix: ``sqrt(lambda_max)`` of the smaller of
    ``a^T a`` and ``a a^T``.  Raises ValueError if ``a`` is empty, ragged or has a non-finite entry."""
    rows, cols = _shape(a)
    _finite(a, "matrix")
    if cols <= rows:
        at = list(zip(*a))
        gram = [[left_sum(x * y for x, y in zip(ci, cj)) for cj in at] for ci in at]
    else:
        gram = [[left_sum(x * y for x, y in zip(ri, rj)) for rj in a] for ri in a]
    return math.sqrt(max(0.0, symmetric_eigenvalues(gram)[-1]))
