"""Swarm-robotics environments: collective construction (and more) as PettingZoo parallel envs."""

from swarmenv.registry import ENV_IDS, batched_env, parallel_env

__all__ = ["ENV_IDS", "batched_env", "parallel_env"]
__version__ = "0.1.0"
