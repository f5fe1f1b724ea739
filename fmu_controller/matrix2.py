"""Closed-form 2x2 matrix helpers (SPEC section 6: far cheaper than numpy.linalg per call)."""
import math


def matvec(a, x):
    """``a @ x`` for ``a = ((a11, a12), (a21, a22))``."""
    return [a[0][0] * x[0] + a[0][1] * x[1], a[1][0] * x[0] + a[1][1] * x[1]]


def inverse_symmetric(m11, m12, m22):
    """Inverse of the symmetric matrix [[m11, m12], [m12, m22]] as a nested tuple."""
    det = m11 * m22 - m12 * m12
    return ((m22 / det, -m12 / det), (-m12 / det, m11 / det))


def spectral_norm(a):
    """Largest singular value of the 2x2 matrix ``a``: sqrt of the largest eigenvalue of a^T a."""
    frobenius2 = sum(x * x for row in a for x in row)
    det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return math.sqrt(0.5 * (frobenius2 + math.sqrt(max(frobenius2 * frobenius2 - 4.0 * det * det, 0.0))))
