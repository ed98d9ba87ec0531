"""ndob: disturbance-observer-based trajectory-tracking control of robot manipulators.

The library implements Mohammadi, Marquez and Tavakoli's nonlinear disturbance observer and
computed-torque law for any serial manipulator, inside a sampled-data simulator:

    from ndob.models import Scara
    from ndob.controllers import ComputedTorque, DisturbanceCompensated
    from ndob.observers import PaperObserver
    from ndob.simulation import RigidBodyPlant, SimulationSettings, simulate

Subpackages: `models`, `disturbances`, `references`, `observers`, `controllers`,
`simulation`, `analysis`, `scenario`, `io`, `fast`, `sweep`.
"""

__version__ = "0.1.0"
