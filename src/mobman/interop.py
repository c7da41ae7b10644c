"""The former name of :mod:`mobman.control_interop`: python-control systems of mobman's
plant, reference and controllers (extra ``mobman[control]``).

The module is python-control only, so its name now says so; this alias stays because the
README and the docs site showed ``from mobman.interop import as_nlsys``. It re-exports
every public name of :mod:`mobman.control_interop` (the same objects)::

    from mobman.control_interop import as_nlsys   # the name to use
    from mobman.interop import as_nlsys           # still works
"""

from __future__ import annotations

from mobman.control_interop import (
    DISTURBANCE_LABELS,
    REFERENCE_LABELS,
    STATE_LABELS,
    TORQUE_LABELS,
    MobmanSystems,
    as_nlsys,
    controller_nlsys,
    plant_nlsys,
    reference_nlsys,
    reference_samples,
    reference_vector,
    smoothed,
)

__all__ = ["DISTURBANCE_LABELS", "REFERENCE_LABELS", "STATE_LABELS", "TORQUE_LABELS",
           "MobmanSystems", "as_nlsys", "controller_nlsys", "plant_nlsys", "reference_nlsys",
           "reference_samples", "reference_vector", "smoothed"]
