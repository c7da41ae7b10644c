"""Former name of :mod:`mobman.sampled_loop` (the sampled joint loop's mathematics).

Kept because mobman 0.1's README and docs told users to import from it
(``mobman.stability.critical_inertia``); new code imports :mod:`mobman.sampled_loop`. The
scenario-level prediction that used to live here is
:func:`mobman.reporting.loop_prediction.predict_joint2_loop`.
"""

from mobman.sampled_loop import (
    Scalar,
    critical_inertia,
    joint_loop_matrix,
    spectral_radius,
    time_inertia_below,
    time_inertia_reaches,
)

__all__ = ["Scalar", "critical_inertia", "joint_loop_matrix", "spectral_radius",
           "time_inertia_below", "time_inertia_reaches"]
