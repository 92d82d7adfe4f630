"""One shared, pure training loop for pretraining and for every adaptation method.

``make_adapt(config) -> adapt(key, env_params, pretrained, method) -> (params, Metrics)``

``adapt`` is built from nested ``lax.scan`` (iterations -> time steps) and contains
no Python control flow on traced values, so ``jax.jit(jax.vmap(adapt))`` runs a
whole sweep (methods x changes x seeds) as one program. The method is data
(:class:`irljax.methods.MethodParams`); the static :class:`TrainConfig` fixes the
shapes and the base learner.

Algorithm 3 of the paper, one iteration (``n`` = iteration, ``eta`` = episodes seen):

1. behaviour policy: relaxed (uniform, eq. 9) while ``eta < k``; otherwise PRPG's
   reuse choice (Algorithm 4) if ``reuse_prob > 0``; otherwise the current policy;
2. sample m episodes (:func:`irljax.rollout.rollout`);
3. per-decision ratios (eq. 11), episode weights (eq. 12) or RWR transforms;
4. gradient of the surrogate ``sum_t c_t A_t log pi(a_t|s_t)`` (eqs. 11, 13), one
   step of the base learner (REINFORCE via optax, or TRPO);
5. ``eta += m``, ``u += du``, ``psi *= decay``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct

import envs as envs_lib
from irljax import methods as M
from irljax.policy import GaussianMLP, gaussian_kl, gaussian_logp
from irljax.rollout import (
    CURRENT,
    RELAXED_NET,
    REUSED,
    UNIFORM,
    Batch,
    discounted_reward_to_go,
    rollout,
)

LEARNERS = ("reinforce", "trpo")
OPTIMIZERS = ("adam", "sgd")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Static configuration (shapes and program structure). Hashable.

    Attributes:
      env: environment id (see ``envs.registered()``).
      iterations: policy iterations J.
      batch_episodes: episodes per iteration m.
      horizon: episode length H (None = the env's).
      hidden: hidden layer sizes of the Gaussian MLP.
      init_log_std: initial log std of the policy (0 = std 1, as rllab / the public code).
      tanh_mean: bound the mean with tanh (public code) instead of a linear head.
      normalize_actions: the policy acts in [-1, 1]^A mapped onto the env's action box
        (rllab's ``normalize``, used by the paper's benchmark and the public code).
      learner: ``reinforce`` (optax step on the surrogate) or ``trpo``.
      optimizer: ``adam`` (default; rllab's VPG) or ``sgd`` (public code).
      cg_iters, ls_steps: TRPO's conjugate-gradient iterations and line-search halvings.
    """

    env: str = "nav-I"
    iterations: int = 100
    batch_episodes: int = 20
    horizon: int | None = None
    hidden: tuple[int, ...] = (100, 100)
    init_log_std: float = 0.0
    tanh_mean: bool = False
    normalize_actions: bool = True
    learner: str = "reinforce"
    optimizer: str = "adam"
    cg_iters: int = 10
    ls_steps: int = 10

    def __post_init__(self):
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown learner {self.learner!r}; valid: {', '.join(LEARNERS)}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(
                f"unknown optimizer {self.optimizer!r}; valid: {', '.join(OPTIMIZERS)}"
            )
        for name in ("iterations", "batch_episodes"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.horizon is not None and (not isinstance(self.horizon, int) or self.horizon < 1):
            raise ValueError(f"horizon must be a positive integer or None, got {self.horizon!r}")
        for name in ("tanh_mean", "normalize_actions"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if isinstance(self.init_log_std, bool) or not isinstance(self.init_log_std, int | float):
            raise ValueError(f"init_log_std must be a number, got {self.init_log_std!r}")
        if not isinstance(self.hidden, tuple | list):
            raise ValueError(
                f"hidden must be a tuple of layer sizes, e.g. (100, 100), got {self.hidden!r}"
            )
        if not self.hidden or any((not isinstance(h, int)) or h < 1 for h in self.hidden):
            raise ValueError(f"hidden must be positive integers, got {self.hidden!r}")
        envs_lib.make(self.env)  # unknown env -> clear error listing the valid ones
        object.__setattr__(self, "hidden", tuple(self.hidden))

    def replace(self, **kw) -> TrainConfig:
        valid = {f.name for f in dataclasses.fields(self)}
        bad = sorted(set(kw) - valid)
        if bad:
            raise ValueError(f"unknown config key(s) {bad}; valid keys: {', '.join(sorted(valid))}")
        return dataclasses.replace(self, **kw)


@struct.dataclass
class Metrics:
    """Per-iteration outputs, each [J]."""

    avg_return: jax.Array  # mean undiscounted return of the m sampled episodes
    behaviour: jax.Array  # int: rollout.CURRENT / UNIFORM / RELAXED_NET / REUSED
    mean_weight_max: jax.Array  # max episode weight (diagnostic)
    episode_length: jax.Array  # mean episode length
    grad_norm: jax.Array
    finite: jax.Array  # bool: params and returns finite after this iteration


@struct.dataclass
class LoopState:
    params: Any
    opt_state: Any
    relaxed_net: Any
    episodes_seen: jax.Array
    u: jax.Array
    psi: jax.Array
    scores: jax.Array  # [2] (old policy, current policy)
    used: jax.Array  # [2]
    key: jax.Array


def policy_network(config: TrainConfig, env) -> GaussianMLP:
    return GaussianMLP(env.action_size, config.hidden, config.init_log_std, config.tanh_mean)


def init_policy(config: TrainConfig, key: jax.Array):
    """Fresh policy parameters for ``config``'s env."""
    env = envs_lib.make(config.env)
    net = policy_network(config, env)
    return net.init(key, jnp.zeros((env.obs_size,), jnp.float32))


def _base_optimizer(config: TrainConfig) -> optax.GradientTransformation:
    # The learning rate is traced (a MethodParams leaf), so it is applied outside optax.
    return optax.scale_by_adam() if config.optimizer == "adam" else optax.identity()


def make_adapt(config: TrainConfig):
    """Build the pure adaptation function for ``config``.

    Returns:
      ``adapt(key, env_params, pretrained, method) -> (final_params, Metrics)``:
      ``pretrained`` is a policy pytree (theta*_{t-1}; ignored when
      ``method.init_from_pretrained == 0``), ``method`` a ``MethodParams``.
    """
    env = envs_lib.make(config.env)
    horizon = config.horizon or env.horizon
    m = config.batch_episodes
    net = policy_network(config, env)
    apply_fn = net.apply
    opt = _base_optimizer(config)
    log_uniform = (
        -env.action_size * math.log(2.0)
        if config.normalize_actions
        else -math.log(env.action_space.volume)
    )
    if config.learner == "trpo":
        from irljax import trpo

    def iteration(ls: LoopState, n, env_params, pretrained, method: M.MethodParams):
        # (4 keys: one is spare; kept so recorded results stay reproducible)
        key, _, k_reuse, k_roll = jax.random.split(ls.key, 4)
        # 1. behaviour policy
        relax = ls.episodes_seen < method.relaxed_episodes
        p_old = M.reuse_probability(ls.scores, method.reuse_temperature)
        k_c, k_psi = jax.random.split(k_reuse)
        choose_old = jax.random.bernoulli(k_c, p_old)
        use_old = (method.reuse_prob > 0) & choose_old & jax.random.bernoulli(k_psi, ls.psi)
        use_uniform = relax & (method.relax_kind == M.RELAX_UNIFORM)
        use_relaxed_net = relax & (method.relax_kind == M.RELAX_NETWORK)
        use_old = use_old & ~relax
        behaviour = jnp.select(
            [use_uniform, use_relaxed_net, use_old], [UNIFORM, RELAXED_NET, REUSED], CURRENT
        ).astype(jnp.int32)
        beh_params = jax.tree.map(
            lambda cur, rel, old: jnp.where(use_relaxed_net, rel, jnp.where(use_old, old, cur)),
            ls.params,
            ls.relaxed_net,
            pretrained,
        )
        # 2. sample
        batch: Batch = rollout(
            env,
            apply_fn,
            k_roll,
            env_params,
            beh_params,
            use_uniform,
            m,
            horizon,
            config.normalize_actions,
        )
        # 3. ratios and weights (no gradient)
        mean_b, log_std_b = apply_fn(beh_params, batch.obs)
        logp_beh = jnp.where(
            use_uniform, log_uniform, gaussian_logp(mean_b, log_std_b, batch.actions)
        )
        mean_old, log_std_old = apply_fn(ls.params, batch.obs)
        logp_old = gaussian_logp(mean_old, log_std_old, batch.actions)
        on_policy = behaviour == CURRENT
        ratio = jnp.where(
            on_policy, 1.0, M.per_decision_ratio(logp_old, logp_beh, batch.mask, method)
        )
        rtg = discounted_reward_to_go(batch.rewards, batch.mask, method.gamma)
        disc_returns = rtg[:, 0]
        avg_return = batch.rewards.sum(-1).mean()
        exploration = jnp.exp(log_std_old).mean()
        signal, weights = M.episode_signal(rtg, batch.mask, disc_returns, ls.u, exploration, method)
        coef = jax.lax.stop_gradient(ratio * signal * batch.mask)
        norm = jnp.maximum(batch.mask.sum(), 1.0)

        # 4. base learner step
        def surrogate(p):
            mean, log_std = apply_fn(p, batch.obs)
            logp = gaussian_logp(mean, log_std, batch.actions)
            return jnp.sum(jnp.exp(logp - logp_old) * coef) / norm

        if config.learner == "reinforce":
            grads = jax.grad(lambda p: -surrogate(p))(ls.params)
            updates, opt_state = opt.update(grads, ls.opt_state, ls.params)
            params = jax.tree.map(lambda p, u: p - method.lr * u, ls.params, updates)
            grad_norm = _global_norm(grads)
        else:
            valid = batch.mask

            def kl_fn(p):
                mean, log_std = apply_fn(p, batch.obs)
                kl = gaussian_kl(mean_old, log_std_old, mean, log_std)
                return jnp.sum(kl * valid) / norm

            trpo_config = trpo.TRPOConfig(
                max_kl=method.max_kl,
                damping=method.cg_damping,
                cg_iters=config.cg_iters,
                ls_steps=config.ls_steps,
            )
            params, info = trpo.trpo_step(ls.params, surrogate, kl_fn, trpo_config)
            opt_state = ls.opt_state
            grad_norm = info.grad_norm  # trpo_step already differentiated the surrogate

        # 5. bookkeeping
        batch_score = avg_return + method.reuse_score_shift
        s_old, u_old = M.update_score(ls.scores[0], ls.used[0], batch_score)
        s_new, u_new = M.update_score(ls.scores[1], ls.used[1], batch_score)
        scores = jnp.where(
            use_old, jnp.stack([s_old, ls.scores[1]]), jnp.stack([ls.scores[0], s_new])
        )
        used = jnp.where(use_old, jnp.stack([u_old, ls.used[1]]), jnp.stack([ls.used[0], u_new]))
        finite = jnp.isfinite(avg_return) & jnp.all(
            jnp.stack([jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(params)])
        )
        new_ls = LoopState(
            params=params,
            opt_state=opt_state,
            relaxed_net=ls.relaxed_net,
            episodes_seen=ls.episodes_seen + m,
            u=ls.u + method.du,
            psi=ls.psi * method.reuse_decay,
            scores=scores,
            used=used,
            key=key,
        )
        metrics = Metrics(
            avg_return=avg_return,
            behaviour=behaviour,
            mean_weight_max=weights.max(),
            episode_length=batch.mask.sum(-1).mean(),
            grad_norm=grad_norm,
            finite=finite,
        )
        return new_ls, metrics

    def adapt(key: jax.Array, env_params, pretrained, method: M.MethodParams):
        k_init, k_relax, k_loop = jax.random.split(key, 3)
        obs0 = jnp.zeros((env.obs_size,), jnp.float32)
        fresh = net.init(k_init, obs0)
        params = jax.tree.map(
            lambda pre, fr: jnp.where(method.init_from_pretrained > 0.5, pre, fr), pretrained, fresh
        )
        ls = LoopState(
            params=params,
            opt_state=opt.init(params),
            relaxed_net=net.init(k_relax, obs0),
            episodes_seen=jnp.float32(0.0),
            u=method.u0.astype(jnp.float32),
            psi=method.reuse_prob.astype(jnp.float32),
            scores=jnp.zeros(2, jnp.float32),
            used=jnp.zeros(2, jnp.float32),
            key=k_loop,
        )
        ls, metrics = jax.lax.scan(
            lambda c, n: iteration(c, n, env_params, pretrained, method),
            ls,
            jnp.arange(config.iterations),
        )
        return ls.params, metrics

    return adapt


def make_pretrain(config: TrainConfig):
    """``pretrain(key, env_params, method) -> (params, Metrics)``: learn theta* on M_{t-1}
    from a random init (``method`` should have ``init_from_pretrained == 0``, e.g.
    ``make_method("scratch")``)."""
    adapt = make_adapt(config)

    def pretrain(key, env_params, method: M.MethodParams):
        dummy = init_policy_shapes(config)
        return adapt(key, env_params, dummy, method)

    return pretrain


def init_policy_shapes(config: TrainConfig):
    """Zeros with the policy's structure (a placeholder for 'no pretrained policy')."""
    shapes = jax.eval_shape(lambda k: init_policy(config, k), jax.random.key(0))
    return jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)


def _global_norm(tree) -> jax.Array:
    return jnp.sqrt(sum(jnp.sum(jnp.square(x)) for x in jax.tree.leaves(tree)))
