"""Train PPO (stable-baselines3) on the flat face, then score it on the test people.

    pip install -e ".[rl]"
    python examples/train_ppo.py --steps 200000 --out runs/ppo_flat

The learner drives the TCP and the push (``hit_sim/AssemblyFlat-v0``, optionally as a residual on
the HIT system with ``--residual hit``); its episodes meet the train people (``subjects="all"``,
``split="train"``) and it is scored on the test people, with the episode's safety cost
(``info["cost"]``) beside the return. Each action is held for ``--repeat`` ticks.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import hit_sim.env


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200_000, help="environment steps to train for")
    p.add_argument("--n-steps", type=int, default=1024, help="PPO's rollout length per environment")
    p.add_argument("--envs", type=int, default=1, help="environments stepped side by side")
    p.add_argument("--time-limit", type=float, default=120.0, help="episode length [s]")
    p.add_argument("--repeat", type=int, default=3, help="ticks each action is held for")
    p.add_argument("--residual", choices=["hit"], default=None, help="correct the HIT system instead")
    p.add_argument("--eval-episodes", type=int, default=4, help="test-people episodes to score")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/ppo_flat"))
    args = p.parse_args(argv)

    kwargs = {"overrides": [f"time_limit={args.time_limit}"], "residual": args.residual, "subjects": "all",
              "action_repeat": args.repeat}
    train = make_vec_env(hit_sim.env.FLAT_ENV_ID, n_envs=args.envs, seed=args.seed,
                         env_kwargs={**kwargs, "split": "train"})
    model = PPO("MultiInputPolicy", train, n_steps=args.n_steps, batch_size=min(256, args.n_steps * args.envs),
                seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.steps)
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "model")

    import gymnasium

    test = gymnasium.make(hit_sim.env.FLAT_ENV_ID, **kwargs, split="test")
    returns, costs = [], []
    for episode in range(args.eval_episodes):
        obs, _ = test.reset(seed=10_000 + episode)
        ret = cost = 0.0
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, term, trunc, info = test.step(action)
            ret += reward
            cost += info["cost"]
            if term or trunc:
                break
        returns.append(ret)
        costs.append(cost)
    print(f"test people, {args.eval_episodes} episodes: return {np.mean(returns):.3f}, cost {np.mean(costs):.1f}, "
          f"model {args.out / 'model.zip'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
