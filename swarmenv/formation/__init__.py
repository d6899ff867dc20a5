"""Formation control: ``python -m swarmenv.formation run CONTROLLER`` (env: ``swarmenv.envs.formation``)."""

from swarmenv.envs.formation.controllers import CONTROLLERS, make_controller

__all__ = ["CONTROLLERS", "make_controller"]
