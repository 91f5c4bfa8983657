"""Multibody model of the 1:4 scaled bogie on four rollers (SBTR / RT-SBTR), ROS-free.

Public API::

    from rig_core.model import RigModel, load_parameters, load_scenario, list_scenarios, Scenario
"""

from rig_core.model.errors import ModelError, ParameterError
from rig_core.model.layout import BODY_NAMES, N_STATE, STATE, STATE_INDEX
from rig_core.model.parameters import RigParameters, load_parameters
from rig_core.model.rig_model import RECORD_COLUMNS, RigModel
from rig_core.model.scenarios import Scenario, list_scenarios, load_scenario

__all__ = [
    "BODY_NAMES",
    "N_STATE",
    "RECORD_COLUMNS",
    "STATE",
    "STATE_INDEX",
    "ModelError",
    "ParameterError",
    "RigModel",
    "RigParameters",
    "Scenario",
    "list_scenarios",
    "load_parameters",
    "load_scenario",
]
