"""Controller gains, validated at the boundary (paper values as defaults)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError

FloatArray = npt.NDArray[np.float64]


def check_positive_definite(name: str, value: object, size: int) -> FloatArray:
    """A ``(size, size)`` symmetric positive-definite matrix from a matrix or its diagonal.

    Raises :class:`MobmanInputError` naming ``name`` with the shape or eigenvalues found.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape == (size,):
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise MobmanInputError(
            f"{name} must be a {size}x{size} matrix or its {size} diagonal entries, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
        raise MobmanInputError(f"{name} must be symmetric, got {arr.tolist()}")
    eig = np.linalg.eigvalsh(arr)
    if eig[0] <= 0:
        raise MobmanInputError(
            f"{name} must be positive definite, got eigenvalues {np.round(eig, 6).tolist()}"
        )
    return arr


def check_vector(name: str, value: object, size: int, *, nonnegative: bool = False) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise MobmanInputError(f"{name} must have {size} entries, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise MobmanInputError(f"{name} must be >= 0 element-wise, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class ControllerGains:
    """All gains of the paper's controllers (Section 6 values by default).

    ======================  ======  =====================================================
    field                   shape   meaning
    ======================  ======  =====================================================
    k1, k2, k3              scalar  kinematic controller, Eq. (14) (1/s, 1/m^2..., > 0)
    k                       (2,2)   arm filter, ``r = e_dot + k e`` (Eq. 21, [reading])
    kappa1                  (2,2)   platform velocity feedback, Eq. (41)
    kappa2                  (2,2)   arm feedback on ``r``, Eq. (42)
    Gamma1, Gamma2          (4,4)   adaptation gains, Eqs. (47)-(48) (``Gamma^-1``)
    mu1, mu2                (4,4)   sigma-modification, Eqs. (47)-(48)
    Theta1_0, Theta2_0      (4,)    initial ``Theta_hat`` (>= 0)
    Theta1_const, ..._const (4,)    constant bounds of the robust baseline (>= 0)
    boundary_layer          scalar  0: ``sign`` as printed; > 0: ``sat(x / eps)``
    ======================  ======  =====================================================
    """

    k1: float = 10.0
    k2: float = 5.0
    k3: float = 4.0
    k: FloatArray = field(default_factory=lambda: np.diag([5.0, 5.0]))
    kappa1: FloatArray = field(default_factory=lambda: np.diag([50.0, 50.0]))
    kappa2: FloatArray = field(default_factory=lambda: np.diag([150.0, 150.0]))
    Gamma1: FloatArray = field(default_factory=lambda: np.diag([5.0] * 4))
    Gamma2: FloatArray = field(default_factory=lambda: np.diag([5.0] * 4))
    mu1: FloatArray = field(default_factory=lambda: np.diag([0.5] * 4))
    mu2: FloatArray = field(default_factory=lambda: np.diag([0.5] * 4))
    Theta1_0: FloatArray = field(default_factory=lambda: np.zeros(4))
    Theta2_0: FloatArray = field(default_factory=lambda: np.zeros(4))
    Theta1_const: FloatArray = field(default_factory=lambda: np.ones(4))
    Theta2_const: FloatArray = field(default_factory=lambda: np.ones(4))
    boundary_layer: float = 0.0

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise MobmanInputError(f"gains.{name} must be a number > 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name, size in (("k", 2), ("kappa1", 2), ("kappa2", 2), ("Gamma1", 4), ("Gamma2", 4), ("mu1", 4), ("mu2", 4)):
            object.__setattr__(self, name, check_positive_definite(f"gains.{name}", getattr(self, name), size))
        for name in ("Theta1_0", "Theta2_0", "Theta1_const", "Theta2_const"):
            object.__setattr__(self, name, check_vector(f"gains.{name}", getattr(self, name), 4, nonnegative=True))
        bl = self.boundary_layer
        if not (isinstance(bl, (int, float)) and math.isfinite(bl) and bl >= 0):
            raise MobmanInputError(f"gains.boundary_layer must be a number >= 0, got {bl!r}")
        # Pre-computed inverses used by Eqs. (47)-(48) in the hot loop.
        object.__setattr__(self, "_Gamma1_inv", np.linalg.inv(self.Gamma1))
        object.__setattr__(self, "_Gamma2_inv", np.linalg.inv(self.Gamma2))

    def replace(self, **changes: object) -> ControllerGains:
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(kw)
        if unknown:
            raise MobmanInputError(f"unknown gain(s) {sorted(unknown)}; expected some of {sorted(kw)}")
        kw.update(changes)
        return ControllerGains(**kw)


PAPER_GAINS = ControllerGains()
