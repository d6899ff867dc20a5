"""The PettingZoo face under the RL libraries people put on it: SuperSuit's vector wrappers and
TorchRL's PettingZooWrapper give the same numbers as stepping the env by hand."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import swarmenv

supersuit = pytest.importorskip("supersuit")
torchrl_pz = pytest.importorskip("torchrl.envs.libs.pettingzoo")

# one env of each family, small enough to step quickly
ENVS = [("construction-level1", {"morphology": "3", "lifetime": 12}),
        ("formation", {}),
        ("assembly", {"robots": 4}),
        ("terrain-basic", {"robots": 4})]


def _actions(env, steps: int, seed: int) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        acts = {}
        for a in env.possible_agents:
            space = env.action_space(a)
            acts[a] = (space.low + rng.random(space.shape) * (space.high - space.low)).astype(
                space.dtype)
        out.append(acts)
    return out


def _by_hand(env_id: str, kwargs: dict, seed: int, actions: list[dict]) -> tuple[list, list]:
    env = swarmenv.parallel_env(env_id, **kwargs)
    obs, _ = env.reset(seed=seed)
    frames, rewards = [np.stack([obs[a] for a in env.possible_agents])], []
    for acts in actions:
        obs, rew, *_ = env.step(acts)
        frames.append(np.stack([obs[a] for a in env.possible_agents]))
        rewards.append(np.array([rew[a] for a in env.possible_agents]))
    return frames, rewards


@pytest.mark.parametrize(("env_id", "kwargs"), ENVS, ids=[e for e, _ in ENVS])
def test_supersuit_vector_env_equals_the_envs_stepped_by_hand(env_id: str, kwargs: dict):
    steps = 6
    env = swarmenv.parallel_env(env_id, **kwargs)
    vec = supersuit.concat_vec_envs_v1(supersuit.pettingzoo_env_to_vec_env_v1(env), 2,
                                       num_cpus=0, base_class="gymnasium")
    n = len(env.possible_agents)
    assert vec.num_envs == 2 * n
    copies = [_actions(env, steps, s) for s in (1, 2)]
    obs, _ = vec.reset(seed=10)  # SuperSuit seeds copy i with 10 + i
    got_obs, got_rew = [obs], []
    for t in range(steps):
        flat = np.concatenate([np.stack([c[t][a] for a in env.possible_agents]) for c in copies])
        obs, rew, *_ = vec.step(flat)
        got_obs.append(obs)
        got_rew.append(rew)
    for i, acts in enumerate(copies):
        frames, rewards = _by_hand(env_id, kwargs, 10 + i, acts)
        rows = slice(i * n, (i + 1) * n)
        for t, frame in enumerate(frames):
            np.testing.assert_array_equal(got_obs[t][rows], frame, err_msg=f"copy {i} step {t}")
        for t, reward in enumerate(rewards):
            np.testing.assert_allclose(got_rew[t][rows], reward, err_msg=f"copy {i} step {t}")
    vec.close()


@pytest.mark.parametrize(("env_id", "kwargs"), ENVS, ids=[e for e, _ in ENVS])
def test_torchrl_pettingzoo_wrapper_rollout_equals_the_env_stepped_by_hand(env_id: str,
                                                                         kwargs: dict):
    import torch

    steps = 6
    with warnings.catch_warnings():  # TorchRL warns about any PettingZoo but the one it pins
        warnings.simplefilter("ignore", UserWarning)
        wrapped = torchrl_pz.PettingZooWrapper(env=swarmenv.parallel_env(env_id, **kwargs),
                                               use_mask=False, categorical_actions=False,
                                               return_state=False)
    assert list(wrapped.group_map) == ["robot"]
    agents = wrapped.group_map["robot"]
    actions = _actions(swarmenv.parallel_env(env_id, **kwargs), steps, 4)
    td = wrapped.reset(seed=3)  # a seeded reset reaches the env
    frames, rewards = _by_hand(env_id, kwargs, 3, actions)
    np.testing.assert_allclose(td["robot", "observation"].numpy(), frames[0], rtol=1e-6)
    for t, acts in enumerate(actions):
        td["robot", "action"] = torch.as_tensor(np.stack([acts[a] for a in agents]))
        td = wrapped.step(td)["next"]
        np.testing.assert_allclose(td["robot", "observation"].numpy(), frames[t + 1], rtol=1e-6,
                                   atol=1e-6, err_msg=f"step {t}")
        np.testing.assert_allclose(td["robot", "reward"].numpy()[:, 0], rewards[t], rtol=1e-6,
                                   atol=1e-7, err_msg=f"step {t}")
    if env_id.startswith("construction"):  # lifetime 12: not done yet, then truncated at 12
        assert not td["done"].any()
        for _ in range(12 - steps):
            td["robot", "action"] = torch.full((len(agents), 2), 0.5)
            td = wrapped.step(td)["next"]
        assert td["robot", "truncated"].all() and td["done"].all()
