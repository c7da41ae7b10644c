"""Controller gains, validated at the boundary (paper values as defaults)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError

FloatArray = npt.NDArray[np.float64]


def _readonly(arr: FloatArray) -> FloatArray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


def _as_float_array(name: str, value: object) -> FloatArray:
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise MobmanInputError(f"{name} must be numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MobmanInputError(f"{name} must be numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def check_positive_definite(name: str, value: object, size: int) -> FloatArray:
    """A ``(size, size)`` (or per sample ``(nbatch, size, size)``) symmetric positive-definite
    matrix from a matrix or its diagonal (``(size,)`` or ``(nbatch, size)``), read-only.

    Raises :class:`MobmanInputError` naming ``name`` with the shape or eigenvalues found.
    """
    arr = _as_float_array(name, value)
    if arr.shape[-1:] == (size,) and arr.ndim in (1, 2) and not (arr.ndim == 2 and arr.shape == (size, size)):
        arr = arr[..., None] * np.eye(size)  # diagonal entries (per sample)
    if not (arr.shape == (size, size) or (arr.ndim == 3 and arr.shape[1:] == (size, size) and arr.shape[0] > 0)):
        raise MobmanInputError(
            f"{name} must be a {size}x{size} matrix or its {size} diagonal entries, "
            f"got shape {arr.shape} (a batch adds a leading axis)"
        )
    if not np.allclose(arr, np.swapaxes(arr, -1, -2), rtol=1e-12, atol=1e-12):
        raise MobmanInputError(f"{name} must be symmetric, got {arr.tolist()}")
    eig = np.linalg.eigvalsh(arr)
    if np.any(eig[..., 0] <= 0):
        worst = eig.reshape(-1, size)[int(np.argmin(eig[..., 0].ravel()))]
        raise MobmanInputError(
            f"{name} must be positive definite, got eigenvalues {np.round(worst, 6).tolist()}"
        )
    return _readonly(arr)


def check_vector(name: str, value: object, size: int, *, nonnegative: bool = False) -> FloatArray:
    """``(size,)`` or ``(nbatch, size)`` finite vector, read-only."""
    arr = _as_float_array(name, value)
    if not (arr.shape == (size,) or (arr.ndim == 2 and arr.shape[1] == size and arr.shape[0] > 0)):
        raise MobmanInputError(f"{name} must have {size} entries (or (nbatch, {size})), got shape {arr.shape}")
    if nonnegative and np.any(arr < 0):
        raise MobmanInputError(f"{name} must be >= 0 element-wise, got {arr.tolist()}")
    return _readonly(arr)


def check_scalar(name: str, value: object, *, positive: bool = False, nonnegative: bool = False) -> float | FloatArray:
    """A float or ``(nbatch,)`` array (read-only), ``> 0`` / ``>= 0`` when asked."""
    what = "a number > 0" if positive else "a number >= 0" if nonnegative else "a number"
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise MobmanInputError(f"{name} must be {what}, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MobmanInputError(f"{name} must be {what}, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be {what}, got {value!r}")
    if arr.ndim > 1 or (arr.ndim == 1 and arr.size == 0):
        raise MobmanInputError(f"{name} must be a number or an (nbatch,) array, got shape {arr.shape}")
    if positive and np.any(arr <= 0):
        raise MobmanInputError(f"{name} must be a number > 0, got {value!r}")
    if nonnegative and np.any(arr < 0):
        raise MobmanInputError(f"{name} must be a number >= 0, got {value!r}")
    return float(arr) if arr.ndim == 0 else _readonly(arr)


def matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    """``A x`` row by row: ``A (k, m)`` shared or ``(nbatch, k, m)`` per sample, ``x (nbatch, m)``."""
    if A.ndim == 2:
        return x @ A.T
    return np.einsum("nij,nj->ni", A, x)


def col(a: float | FloatArray) -> float | FloatArray:
    """A per-sample scalar ``(nbatch,)`` as ``(nbatch, 1)`` to scale ``(nbatch, k)`` rows."""
    return a[:, None] if np.ndim(a) else a


#: Ways of tracking the platform reference (see ``ControllerGains.tracking``).
TRACKING_MODES = ("printed", "axle")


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
    tracking                str     ``"printed"``: Eq. (13)-(14) at C as printed;
                                    ``"axle"``: the same law on the axle points of the
                                    robot and of a virtual robot reference (use a
                                    reference with ``d = nominal d``), the consistent
                                    way to track curved paths
    coriolis                bool    robust laws only: add the nominal velocity terms
                                    ``C11bar nu`` to Eq. (43) (the paper leaves them to
                                    the robust bound; on a curved path they are a
                                    steady force the bound cannot cancel)
    ======================  ======  =====================================================

    Every numeric field may carry a leading batch axis (one gain set per sample):
    scalars ``(nbatch,)``, vectors ``(nbatch, 4)``, matrices ``(nbatch, n, n)``. Arrays are
    stored as read-only copies, so a shared default can never be changed by a caller.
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
    boundary_layer: float | FloatArray = 0.0
    tracking: str = "printed"
    coriolis: bool = False

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3"):
            object.__setattr__(self, name, check_scalar(f"gains.{name}", getattr(self, name), positive=True))
        for name, size in (("k", 2), ("kappa1", 2), ("kappa2", 2), ("Gamma1", 4), ("Gamma2", 4), ("mu1", 4), ("mu2", 4)):
            object.__setattr__(self, name, check_positive_definite(f"gains.{name}", getattr(self, name), size))
        for name in ("Theta1_0", "Theta2_0", "Theta1_const", "Theta2_const"):
            object.__setattr__(self, name, check_vector(f"gains.{name}", getattr(self, name), 4, nonnegative=True))
        object.__setattr__(self, "boundary_layer",
                           check_scalar("gains.boundary_layer", self.boundary_layer, nonnegative=True))
        if self.tracking not in TRACKING_MODES:
            raise MobmanInputError(f"gains.tracking must be one of {list(TRACKING_MODES)}, got {self.tracking!r}")
        if not isinstance(self.coriolis, (bool, np.bool_)):
            raise MobmanInputError(f"gains.coriolis must be true or false, got {self.coriolis!r}")
        sizes = {np.shape(getattr(self, f.name))[0] for f in fields(self) if f.name in _BATCH_NDIM
                 and np.ndim(getattr(self, f.name)) == _BATCH_NDIM[f.name]}
        if len(sizes) > 1:
            raise MobmanInputError(f"gains have different batch sizes {sorted(sizes)}")
        # derived once at construction (immutable, read-only), used by Eqs. (47)-(48)
        object.__setattr__(self, "_Gamma1_inv", _readonly(np.linalg.inv(self.Gamma1)))
        object.__setattr__(self, "_Gamma2_inv", _readonly(np.linalg.inv(self.Gamma2)))

    @property
    def nbatch(self) -> int | None:
        """Batch size of the per-sample gains (``None`` when all are shared)."""
        for f in fields(self):
            if f.name in _BATCH_NDIM and np.ndim(getattr(self, f.name)) == _BATCH_NDIM[f.name]:
                return int(np.shape(getattr(self, f.name))[0])
        return None

    @property
    def Gamma1_inv(self) -> FloatArray:
        """``Gamma1^-1`` (Eq. 47 [reading]), ``(4, 4)`` or ``(nbatch, 4, 4)``."""
        return self._Gamma1_inv

    @property
    def Gamma2_inv(self) -> FloatArray:
        """``Gamma2^-1`` (Eq. 48 [reading])."""
        return self._Gamma2_inv

    def replace(self, **changes: object) -> ControllerGains:
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(kw)
        if unknown:
            raise MobmanInputError(f"unknown gain(s) {sorted(unknown)}; expected some of {sorted(kw)}")
        kw.update(changes)
        return ControllerGains(**kw)


_BATCH_NDIM = {"k1": 1, "k2": 1, "k3": 1, "boundary_layer": 1, "k": 3, "kappa1": 3, "kappa2": 3,
               "Gamma1": 3, "Gamma2": 3, "mu1": 3, "mu2": 3, "Theta1_0": 2, "Theta2_0": 2,
               "Theta1_const": 2, "Theta2_const": 2}

#: The paper's Section 6 gains (read-only).
PAPER_GAINS = ControllerGains()
