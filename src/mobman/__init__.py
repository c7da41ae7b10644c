"""mobman — simulation and robust adaptive control of nonholonomic mobile manipulators.

The system of Peng, Yu & Wang (2014), ISA Transactions, doi:10.1016/j.isatra.2014.05.012.

Architecture (one module per concern, dependencies point down the list):

============================  ===========================================================
``mobman.registry``           registries of controllers and plants (names declared once)
``mobman.params``             physical parameters (Table 1) and time-varying schedules
``mobman.model``              the paper's model: S, A_v, M11, C11, ..., reduced dynamics
``mobman.references``         platform (unicycle) and arm references, analytic derivatives
``mobman.disturbances``       tau_d1, tau_d2
``mobman.controllers``        kinematic (Eq. 14), robust adaptive (41-48), baselines
``mobman.plants``             plant interface; paper, SymPy rigid-body and MuJoCo plants
``mobman.simulation``         batch-first closed-loop simulator and its result object
``mobman.metrics``            pure metric functions of a result
``mobman.scenario``           scenarios as validated TOML data
``mobman.runner``             run a scenario's (controller, variant) pairs in parallel
``mobman.reporting``          figures and the reproduction report
``mobman.reproduce``, ``cli``  ``mobman reproduce`` / ``mobman run``
============================  ===========================================================
"""

from mobman import metrics
from mobman.controllers import (
    PAPER_GAINS,
    ControlOutput,
    Controller,
    ControllerGains,
    computed_torque_controller,
    robust_adaptive_controller,
    robust_controller,
)
from mobman.registry import (
    CONTROLLERS,
    PLANTS,
    ControllerSpec,
    PlantSpec,
    SignalSpec,
    make_controller,
    register_controller,
    register_plant,
)
from mobman.disturbances import SinusoidalDisturbance, paper_disturbance, zero_disturbance
from mobman.errors import MissingExtraError, MobmanInputError
from mobman.params import TABLE1_NOMINAL, ParameterSchedule, RobotParams, Sinusoid, table1_actual
from mobman.plants import make_plant
from mobman.plants.paper import paper_plant
from mobman.references import Reference, SinusoidArmReference, UnicycleReference, circle, figure_eight, straight_line
from mobman.scenario import load_scenario, paper_scenario
from mobman.simulation import SimulationResult, initial_state, simulate
import mobman.reporting.figures  # noqa: E402,F401  (registers SimulationResult.plot)

__version__ = "0.1.0"

__all__ = [
    "CONTROLLERS", "PLANTS", "PAPER_GAINS", "ControlOutput", "ControllerSpec", "PlantSpec", "SignalSpec",
    "make_controller", "register_controller", "register_plant", "Controller", "ControllerGains", "MissingExtraError", "MobmanInputError", "ParameterSchedule",
    "Reference", "RobotParams", "SimulationResult", "Sinusoid", "SinusoidArmReference", "SinusoidalDisturbance",
    "TABLE1_NOMINAL", "UnicycleReference", "circle", "computed_torque_controller", "figure_eight", "initial_state",
    "load_scenario", "make_plant", "metrics", "paper_disturbance", "paper_plant", "paper_scenario",
    "robust_adaptive_controller", "robust_controller", "simulate", "straight_line", "table1_actual",
    "zero_disturbance",
]
