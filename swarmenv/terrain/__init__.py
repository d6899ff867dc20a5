"""The three-task scenario run by SWARMORPH-script: ``python -m swarmenv.terrain run`` (env: envs.terrain).

    >>> from swarmenv.terrain import run_scenario
    >>> result = run_scenario(robots=4, seed=0, seconds=30)
    >>> result.robots, result.casualties
    (4, 0)
"""

from swarmenv.terrain.scenario import ARENAS, Scenario, run_scenario

__all__ = ["ARENAS", "Scenario", "run_scenario"]
