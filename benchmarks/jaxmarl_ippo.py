"""The training benchmark's reference: JaxMARL's Overcooked with a PureJaxRL-style IPPO, on the CPU.

Runs only in `.venv-jaxmarl` (`benchmarks/make_jaxmarl_venv.sh`); the ibts package never imports it.

    .venv-jaxmarl/bin/python benchmarks/jaxmarl_ippo.py --updates 4
    .venv-jaxmarl/bin/python benchmarks/jaxmarl_ippo.py --engine --games 4096 --steps 400

Default: the study preset's batch shape on `forced_coord`, one jitted update at a time: a rollout of
32 games x 400 steps by `lax.scan` over vmapped env steps, GAE by a reverse `lax.scan`, then 4 epochs of
PPO on minibatches of about 1024 samples. Actor and critic are 2x64 tanh MLPs on the flattened 650-float
observation, shared by both agents (IPPO: each agent's samples are independent rows). One update is
12,800 env-steps, the unit of `benchmarks.training`. Prints one JSON line: env-steps/s over the timed
updates (the first, which compiles, is not timed).

`--engine`: the environment alone, `--games` games stepped `--steps` times with uniformly random actions in
one jitted `lax.scan` of vmapped steps (the row beside `benchmarks.engine`'s batch-4096 row).
"""

from __future__ import annotations

import argparse
import json
import time

import distrax
import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxmarl import make
from jaxmarl.environments.overcooked import overcooked_layouts


class ActorCritic(nn.Module):
    """pi(a | o) and V(o): two 2x64 tanh MLPs."""

    actions: int

    @nn.compact
    def __call__(self, x: jax.Array) -> tuple[distrax.Categorical, jax.Array]:
        def mlp(y: jax.Array, out: int, gain: float) -> jax.Array:
            for _ in range(2):
                y = nn.tanh(nn.Dense(64, kernel_init=nn.initializers.orthogonal(np.sqrt(2)))(y))
            return nn.Dense(out, kernel_init=nn.initializers.orthogonal(gain))(y)

        return distrax.Categorical(logits=mlp(x, self.actions, 0.01)), mlp(x, 1, 1.0)[..., 0]


def make_update(env, games: int, steps: int, epochs: int, minibatch: int):
    """The jitted update: (runner state) -> (runner state, mean reward of the rollout)."""
    agents = env.agents
    net = ActorCritic(env.action_space(agents[0]).n)
    samples = games * steps * len(agents)
    minibatches = max(1, samples // minibatch)
    optimizer = optax.chain(optax.clip_by_global_norm(0.5), optax.adam(1e-3, eps=1e-5))

    def batch_obs(obs: dict) -> jax.Array:  # {agent: (E, ...)} -> (A*E, F)
        return jnp.concatenate([obs[a].reshape(games, -1) for a in agents])

    def rollout_step(carry, _):
        params, opt_state, env_state, obs, key = carry
        key, act_key, step_key = jax.random.split(key, 3)
        x = batch_obs(obs)
        pi, value = net.apply(params, x)
        action = pi.sample(seed=act_key)
        logp = pi.log_prob(action)
        joint = {a: action[i * games:(i + 1) * games] for i, a in enumerate(agents)}
        obs, env_state, reward, done, _ = jax.vmap(env.step)(jax.random.split(step_key, games), env_state, joint)
        r = jnp.concatenate([reward[a] for a in agents])
        d = jnp.concatenate([done[a] for a in agents]).astype(jnp.float32)
        return (params, opt_state, env_state, obs, key), (x, action, logp, value, r, d)

    def loss_fn(params, x, action, logp_old, adv, target):
        pi, value = net.apply(params, x)
        logp = pi.log_prob(action)
        ratio = jnp.exp(logp - logp_old)
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        policy = -jnp.minimum(ratio * adv, jnp.clip(ratio, 0.8, 1.2) * adv).mean()
        return policy + 0.5 * ((value - target) ** 2).mean() - 0.01 * pi.entropy().mean()

    def epoch(carry, _):
        params, opt_state, batch, key = carry
        key, perm_key = jax.random.split(key)
        order = jax.random.permutation(perm_key, samples)[: minibatches * (samples // minibatches)]
        shuffled = jax.tree_util.tree_map(lambda t: t[order].reshape(minibatches, -1, *t.shape[1:]), batch)

        def step(state, mb):
            params, opt_state = state
            grads = jax.grad(loss_fn)(params, *mb)
            updates, opt_state = optimizer.update(grads, opt_state)
            return (optax.apply_updates(params, updates), opt_state), None

        (params, opt_state), _ = jax.lax.scan(step, (params, opt_state), shuffled)
        return (params, opt_state, batch, key), None

    @jax.jit
    def update(runner):
        (params, opt_state, env_state, obs, key), traj = jax.lax.scan(rollout_step, runner, None, steps)
        x, action, logp, value, reward, done = traj
        _, last_value = net.apply(params, batch_obs(obs))

        def gae(carry, t):
            advantage, following = carry
            value_t, reward_t, done_t = t
            delta = reward_t + 0.99 * following * (1 - done_t) - value_t
            advantage = delta + 0.99 * 0.95 * (1 - done_t) * advantage
            return (advantage, value_t), advantage

        _, advantages = jax.lax.scan(gae, (jnp.zeros_like(last_value), last_value), (value, reward, done),
                                     reverse=True)
        flat = jax.tree_util.tree_map(lambda t: t.reshape(-1, *t.shape[2:]),
                                      (x, action, logp, advantages, advantages + value))
        key, epoch_key = jax.random.split(key)
        (params, opt_state, _, _), _ = jax.lax.scan(epoch, (params, opt_state, flat, epoch_key), None, epochs)
        return (params, opt_state, env_state, obs, key), reward.mean()

    def init(seed: int):
        key = jax.random.PRNGKey(seed)
        key, net_key, reset_key = jax.random.split(key, 3)
        obs, env_state = jax.vmap(env.reset)(jax.random.split(reset_key, games))
        params = net.init(net_key, batch_obs(obs))
        return (params, optimizer.init(params), env_state, obs, key)

    return update, init


def engine_rate(env, games: int, steps: int) -> float:
    """Env-steps/s of `games` games stepped `steps` times with random actions, in one jitted scan."""
    agents = env.agents
    n_actions = env.action_space(agents[0]).n

    @jax.jit
    def run(key):
        key, reset_key = jax.random.split(key)
        _, state = jax.vmap(env.reset)(jax.random.split(reset_key, games))

        def step(carry, _):
            state, key = carry
            key, act_key, step_key = jax.random.split(key, 3)
            actions = jax.random.randint(act_key, (len(agents), games), 0, n_actions)
            joint = {a: actions[i] for i, a in enumerate(agents)}
            _, state, reward, _, _ = jax.vmap(env.step)(jax.random.split(step_key, games), state, joint)
            return (state, key), reward[agents[0]].sum()

        _, rewards = jax.lax.scan(step, (state, key), None, steps)
        return rewards.sum()

    run(jax.random.PRNGKey(0)).block_until_ready()  # compile
    began = time.perf_counter()
    run(jax.random.PRNGKey(1)).block_until_ready()
    return games * steps / (time.perf_counter() - began)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layout", default="forced_coord")
    parser.add_argument("--updates", type=int, default=4, help="timed updates (after one that compiles)")
    parser.add_argument("--games", type=int, default=32)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--minibatch", type=int, default=1024)
    parser.add_argument("--engine", action="store_true", help="time the environment alone")
    args = parser.parse_args()
    env = make("overcooked", layout=overcooked_layouts[args.layout])
    if args.engine:
        print(json.dumps({"reference": "jaxmarl", "config": "engine", "layout": args.layout, "games": args.games,
                          "env_steps_per_s": round(engine_rate(env, args.games, args.steps)),
                          "jax": jax.__version__}), flush=True)
        return
    update, init = make_update(env, args.games, args.steps, args.epochs, args.minibatch)
    runner = init(0)
    runner, _ = update(runner)  # compiles
    jax.block_until_ready(runner)
    rates = []
    for _ in range(args.updates):
        began = time.perf_counter()
        runner, reward = update(runner)
        jax.block_until_ready(reward)
        rates.append(args.games * args.steps / (time.perf_counter() - began))
    print(json.dumps({"reference": "jaxmarl", "config": "ippo", "layout": args.layout, "games": args.games,
                      "steps": args.steps, "epochs": args.epochs, "minibatch": args.minibatch,
                      "obs_size": int(np.prod(env.observation_space(env.agents[0]).shape)),
                      "env_steps_per_s": round(float(np.mean(rates))), "jax": jax.__version__}), flush=True)


if __name__ == "__main__":
    main()
