"""The closed-form 3 × 3 kernels live in :mod:`chasecam.uncertainty.sym3` (one copy)."""

from chasecam.uncertainty.sym3 import cofactors6, det3, inv3, quad_det3

__all__ = ["cofactors6", "det3", "inv3", "quad_det3"]
