"""Long sequences of changes M_1 -> M_2 -> ... -> M_n as one program (issue 12, a first
slice): every method adapts from ITS OWN previous policy, with no fresh pretraining per
change, as the paper's motivation (an environment that keeps changing) asks.

``make_sequence(config) -> sequence(key, env_seq, initial, method) -> SequenceResult``

``env_seq`` is an EnvParams pytree stacked along a leading axis [n]; ``initial`` the
policy on M_0 (e.g. pretrained); the scan over changes calls the shared adaptation loop
(:func:`irljax.train.make_adapt`) once per change, so ``jit(vmap(sequence))`` runs
methods x sequences x seeds together. A method that starts from a fresh init
(``init_from_pretrained == 0``: Random, PRPG) restarts on every change; PRPG reuses the
previous change's final policy, as in the single-change protocol.

Continual-learning measures (Wolczyk et al. 2021, Continual World): after the last
change the final policy is re-evaluated on every environment of the sequence
(``final_returns``); forgetting on change i is the return at the end of its own
adaptation minus the final policy's return there.
"""

from __future__ import annotations

import jax
from flax import struct

from irljax import methods as M
from irljax.policy import distribution
from irljax.rollout import rollout
from irljax.train import Metrics, TrainConfig, make_adapt, make_env, policy_network


@struct.dataclass
class SequenceResult:
    """metrics: per change and iteration, each field [n, J]; end_returns [n]: the mean
    of the last ``window`` iterations of each change; final_returns [n]: the final
    policy's return on every environment of the sequence; forgetting [n]."""

    metrics: Metrics
    end_returns: jax.Array
    final_returns: jax.Array
    forgetting: jax.Array
    final_params: object


def make_evaluate(config: TrainConfig):
    """``evaluate(key, env_params, params, method) -> mean return`` of m fresh episodes
    of the policy itself (no learning)."""
    env = make_env(config.env)
    net = policy_network(config, env)
    horizon = config.horizon or env.horizon

    def evaluate(key, env_params, params, method: M.MethodParams):
        def policy_fn(p, obs):
            return distribution(net, p, obs, method.tanh_mean)

        batch = rollout(
            env,
            policy_fn,
            key,
            env_params,
            params,
            False,
            config.batch_episodes,
            horizon,
            method.normalize_actions,
            config.unroll,
            config.draws_ahead,
        )
        return batch.rewards.sum(-1).mean()

    return evaluate


def make_sequence(config: TrainConfig, window: int = 10):
    """Build ``sequence(key, env_seq, initial, method) -> SequenceResult``."""
    adapt = make_adapt(config)
    evaluate = make_evaluate(config)
    window = min(window, config.iterations)

    def sequence(key, env_seq, initial, method: M.MethodParams) -> SequenceResult:
        n = jax.tree.leaves(env_seq)[0].shape[0]
        k_adapt, k_eval = jax.random.split(key)

        def one_change(params, xs):
            k, env_params = xs
            new_params, metrics = adapt(k, env_params, params, method)
            return new_params, metrics

        final, metrics = jax.lax.scan(one_change, initial, (jax.random.split(k_adapt, n), env_seq))
        final_returns = jax.vmap(lambda k, e: evaluate(k, e, final, method))(
            jax.random.split(k_eval, n), env_seq
        )
        end = metrics.avg_return[:, -window:].mean(-1)
        return SequenceResult(
            metrics=metrics,
            end_returns=end,
            final_returns=final_returns,
            forgetting=end - final_returns,
            final_params=final,
        )

    return sequence


def sample_sequence(env, key: jax.Array, n: int):
    """M_1..M_n: n independent draws of the env's change sampler, stacked [n]."""
    return jax.vmap(env.sample_params)(jax.random.split(key, n))


__all__ = ["SequenceResult", "make_evaluate", "make_sequence", "sample_sequence"]
