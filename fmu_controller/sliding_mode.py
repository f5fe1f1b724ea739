"""What the sliding-mode laws share (docs/mathematics.md section 7)."""
import math


def sig(x, p):
    """``sig^p(x) = |x|^p sign(x)``; finite at x = 0 for every p > 0 (never computes |x|^(p-1))."""
    return math.copysign(abs(x) ** p, x) if x != 0.0 else 0.0
