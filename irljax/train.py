"""One shared, pure training loop for pretraining and for every adaptation method.

``make_adapt(config) -> adapt(key, env_params, pretrained, method) -> (params, Metrics)``

``adapt`` is built from nested ``lax.scan`` (iterations -> time steps) and contains
no Python control flow on traced values, so ``jax.jit(jax.vmap(adapt))`` runs a
whole sweep (profiles x methods x changes x seeds) as one program. The method and the
base learner's numbers are data (:class:`irljax.methods.MethodParams`); the static
:class:`TrainConfig` fixes the shapes and which learner unit (:mod:`irljax.learners`).

Algorithm 3 of the paper, one iteration (``eta`` = episodes seen):

1. behaviour policy (:func:`irljax.methods.choose_behaviour`): relaxed while
   ``eta < k`` (eq. 9), PRPG's reuse (Algorithm 4), or the current policy;
2. sample m episodes (:func:`irljax.rollout.rollout`);
3. importance ratios (eq. 11 and alternatives) and the learning signal (eqs. 12, 13,
   RWR): :func:`irljax.methods.per_decision_ratio`, :func:`irljax.methods.learning_signal`;
4. one step of the base learner on the surrogate ``sum_t c_t A_t log pi(a_t|s_t)``;
5. ``eta += m``, ``u += du``, ``psi *= decay``; the score of the iteration is the
   TARGET policy's mean return (as the authors log it): where the batch came from
   another policy, the current policy is sampled once more for the curve.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

import envs as envs_lib
from irljax import methods as M
from irljax.learners import LEARNERS, Objective, make_learner
from irljax.policy import GaussianMLP, distribution, gaussian_kl, gaussian_logp, init_params
from irljax.rollout import CURRENT, Batch, log_uniform_steps, rollout


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Static configuration (shapes and program structure). Hashable.

    The learner's numbers (optimizer, lr, gamma, baseline, mean head, action scaling,
    initialisation) are traced ``MethodParams`` leaves, not fields here.

    Attributes:
      env: environment id (see ``envs.registered()``).
      iterations: policy iterations J.
      batch_episodes: episodes per iteration m.
      horizon: episode length H (None = the env's).
      hidden: hidden layer sizes of the Gaussian MLP.
      learner: ``reinforce`` (REINFORCE/VPG) or ``trpo``.
      cg_iters, ls_steps: TRPO's conjugate-gradient iterations and line-search halvings.
      target_eval_iterations: in the first this many iterations (None = all), an
        iteration whose batch came from another policy (relaxed, reused) samples the
        current policy once more so that the score is the target policy's return;
        later iterations score the batch (cheaper where no method can relax or reuse
        any more: PRPG's reuse probability decays geometrically).
      on_policy: every method the program runs samples the policy it updates from a
        fresh init (pretraining's ``scratch``: ``init_from_pretrained`` 0, no
        relaxation, no reuse, no episode weighting). The program then leaves out the
        relaxed network, the behaviour choice, the importance ratios and the other
        learning signals (the same numbers as without it for such methods, a program
        about a third smaller to compile); other methods would run as if they were
        ``scratch``. :func:`irljax.plan.train_config` sets it for pretraining.
      unroll: time steps per iteration of the rollout's compiled loop (``lax.scan``'s
        ``unroll``): a GPU knob (fewer, larger loop bodies; a larger program to compile),
        the same numbers up to float rounding (the sweep's returns move in the 7th
        significant digit: XLA fuses the unrolled steps its own way).
      rollout_logp: the importance ratio's behaviour density (eqs. 10-11) is the one the
        rollout computed from the network's output at each step it sampled
        (``Batch.logp_net``), instead of a second forward pass of the behaviour network
        over the whole ``[m, T]`` batch: a third of the batch's forward passes less, the
        same numbers up to float rounding (the matmuls see other shapes). False: the
        second pass (with ``draws_ahead=False`` too: the programs before 2026-12-22 bit
        for bit).
      draws_ahead: the rollout makes every step's random draws before its time loop
        (:func:`irljax.rollout.rollout`): the same draws, a shorter sequential loop, the
        same numbers up to float rounding. False: the draws inside the loop.
    """

    env: str = "nav-I"
    iterations: int = 100
    batch_episodes: int = 20
    horizon: int | None = None
    hidden: tuple[int, ...] = (100, 100)
    learner: str = "reinforce"
    cg_iters: int = 10
    ls_steps: int = 10
    target_eval_iterations: int | None = None
    on_policy: bool = False
    unroll: int = 1
    rollout_logp: bool = True
    draws_ahead: bool = True

    def __post_init__(self):
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown learner {self.learner!r}; valid: {', '.join(LEARNERS)}")
        for name in ("iterations", "batch_episodes", "cg_iters", "ls_steps", "unroll"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        for name in ("horizon", "target_eval_iterations"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ValueError(f"{name} must be a non-negative integer or None, got {v!r}")
        if not isinstance(self.hidden, tuple | list):
            raise ValueError(
                f"hidden must be a tuple of layer sizes, e.g. (100, 100), got {self.hidden!r}"
            )
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden
        ):
            raise ValueError(f"hidden must be positive integers, got {self.hidden!r}")
        for name in ("on_policy", "rollout_logp", "draws_ahead"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        make_env(self.env)  # unknown env -> clear error listing the valid ones
        object.__setattr__(self, "hidden", tuple(self.hidden))

    def replace(self, **kw) -> TrainConfig:
        valid = {f.name for f in dataclasses.fields(self)}
        bad = sorted(set(kw) - valid)
        if bad:
            raise ValueError(f"unknown config key(s) {bad}; valid keys: {', '.join(sorted(valid))}")
        return dataclasses.replace(self, **kw)


_ENVS: dict[str, Any] = {}


def make_env(name: str):
    """``envs.make(name)``, built once per process (MJX envs compile a model)."""
    if name not in _ENVS:
        _ENVS[name] = envs_lib.make(name)
    return _ENVS[name]


@struct.dataclass
class Metrics:
    """Per-iteration outputs, each [J]."""

    avg_return: jax.Array  # the score: mean undiscounted return of the TARGET policy
    behaviour_return: jax.Array  # mean return of the batch that was sampled
    behaviour: jax.Array  # int: rollout.CURRENT / UNIFORM / RELAXED_NET / REUSED / MIXTURE
    mean_weight_max: jax.Array  # max episode weight (diagnostic)
    episode_length: jax.Array  # mean episode length of the sampled batch
    grad_norm: jax.Array
    ess: jax.Array  # effective sample size of the importance ratios (m on-policy)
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
    return GaussianMLP(env.action_size, config.hidden)


def init_policy(config: TrainConfig, key: jax.Array, method: M.MethodParams | None = None):
    """Fresh policy parameters for ``config``'s env (initialised as ``method`` says;
    default: the modern learner's lecun-normal init, std 1)."""
    env = make_env(config.env)
    method = method if method is not None else M.make_method("scratch")
    return init_params(
        policy_network(config, env), key, env.obs_size, method.xavier_init, method.init_log_std
    )


class Loop(NamedTuple):
    """The shared loop as two pure pieces (what :func:`make_adapt` scans, and what a
    stream of unannounced changes drives itself, :mod:`irljax.stream`).

    init(key, pretrained, method) -> LoopState
    step(state, n, env_params, pretrained, method) -> (state, Metrics)
      ``n`` is the iteration index (the scan index in :func:`make_adapt`; a stream's
      detect mode passes a batched "iterations since reset", which is safe only with
      ``target_eval_iterations=None``, as the stream sets it); ``pretrained`` the
      policy the method's importance weights and reuse refer to (theta*_{t-1}).
    """

    init: Callable[..., LoopState]
    step: Callable[..., tuple[LoopState, Metrics]]


# -- the pieces of one iteration (pure; make_loop's step composes them) --------
class Signal(NamedTuple):
    """What a batch teaches the current policy (``old``: the policy before this
    iteration's step), all without gradient: its per-step densities (the KL's reference
    and the surrogate's denominator), the importance ratios and the surrogate's
    coefficients. Shapes [m, T], except ``weights`` [m] (the episode weights)."""

    mean_old: jax.Array
    log_std_old: jax.Array
    logp_old: jax.Array
    ratio: jax.Array
    coef: jax.Array
    weights: jax.Array


def behaviour_of(key, ls: LoopState, pretrained, method: M.MethodParams, m: int) -> M.Behaviour:
    """Algorithm 3's behaviour policy for the iteration at ``ls`` (relaxed, reused or
    current: :func:`irljax.methods.choose_behaviour`)."""
    return M.choose_behaviour(
        key, method, ls.params, ls.relaxed_net, pretrained, ls.episodes_seen, ls.scores, ls.psi, m
    )


def target_return(
    n, eval_until: int, iterations: int, code, batch_return, sample_current: Callable[[], Batch]
) -> jax.Array:
    """The iteration's score: the target policy's mean return. An on-policy batch is
    its own score; otherwise the current policy is sampled once more
    (``sample_current``), in the first ``eval_until`` iterations only (static)."""

    def evaluate():
        again = sample_current().rewards.sum(-1).mean()
        return jnp.where(code == CURRENT, batch_return, again)

    if eval_until >= iterations:
        return evaluate()
    if eval_until == 0:
        return batch_return
    # n is the scan index here (a batched n only comes with eval_until = iterations,
    # handled above): a real branch even under vmap
    return jax.lax.cond(n < eval_until, evaluate, lambda: batch_return)


def batch_signal(
    net,
    env,
    params,
    beh: M.Behaviour,
    batch: Batch,
    u,
    method: M.MethodParams,
    on_policy: bool = False,
) -> Signal:
    """Importance ratios (eq. 11 and alternatives) and the learning signal (eqs. 12,
    13, RWR) of ``batch`` for the current ``params``, normalised for the surrogate.
    ``on_policy`` (static, ``TrainConfig.on_policy``): the current ``params`` sampled the
    batch and the method weights no episode, so the ratios are exactly 1 (what
    :func:`irljax.methods.importance_ratio` returns for an on-policy batch) and neither
    the behaviour's densities nor the ratio kinds are computed."""
    mean_old, log_std_old = distribution(net, params, batch.obs, method.tanh_mean)
    logp_old = gaussian_logp(mean_old, log_std_old, batch.actions)
    if on_policy:
        # the generic signal below is kept for ratios 1: a hand-simplified one changes
        # XLA's fusion of the gradient and the last bits
        ratio = jnp.ones_like(logp_old)
    else:
        if batch.logp_net is not None:  # recorded by the rollout: no second forward pass
            logp_net = batch.logp_net
        else:
            mean_b, log_std_b = distribution(net, beh.net, batch.obs, method.tanh_mean)
            logp_net = gaussian_logp(mean_b, log_std_b, batch.actions)
        log_u = log_uniform_steps(env, batch.actions, method.normalize_actions)
        ratio = M.importance_ratio(logp_old, logp_net, log_u, batch.mask, beh, method)
    coef, weights = M.learning_signal(
        batch.rewards, batch.mask, ratio, u, jnp.exp(log_std_old).mean(), method
    )
    coef = coef / M.loss_normaliser(batch.mask, method)
    return Signal(mean_old, log_std_old, logp_old, ratio, coef, weights)


def batch_objective(net, batch: Batch, sig: Signal, method: M.MethodParams) -> Objective:
    """The learner's objective: the surrogate ``sum c_t A_t pi(a_t|s_t) / pi_old`` (its
    gradient at the current params is ``sum coef * grad log pi``, eqs. 11, 13) and the
    mean KL from the current policy over the batch's valid steps."""

    def surrogate(p):
        mean, log_std = distribution(net, p, batch.obs, method.tanh_mean)
        return jnp.sum(
            jnp.exp(gaussian_logp(mean, log_std, batch.actions) - sig.logp_old) * sig.coef
        )

    def kl(p):
        mean, log_std = distribution(net, p, batch.obs, method.tanh_mean)
        kls = gaussian_kl(sig.mean_old, sig.log_std_old, mean, log_std) * batch.mask
        return kls.sum() / jnp.maximum(batch.mask.sum(), 1.0)

    # kl's policy outputs and per-step weights: TRPO's Gauss-Newton products
    kl_weights = batch.mask / jnp.maximum(batch.mask.sum(), 1.0)
    return Objective(
        surrogate, kl, lambda p: distribution(net, p, batch.obs, method.tanh_mean), kl_weights
    )


def keep_unless(active, new, old):
    """``new`` where ``active`` else ``old``, leaf by leaf (an inactive iteration,
    ``n >= method.active_iterations``, makes no update)."""
    return jax.tree.map(lambda a, b: jnp.where(active, a, b), new, old)


def all_finite(score, params) -> jax.Array:
    """bool []: the score and every parameter are finite."""
    leaves = [jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(params)]
    return jnp.isfinite(score) & jnp.all(jnp.stack(leaves))


def make_loop(config: TrainConfig) -> Loop:
    """Build the loop's ``init`` and ``step`` (Algorithm 3, one iteration) for ``config``."""
    env = make_env(config.env)
    horizon = config.horizon or env.horizon
    m = config.batch_episodes
    net = policy_network(config, env)
    learner = make_learner(config.learner, config.cg_iters, config.ls_steps)
    eval_until = (
        config.iterations
        if config.target_eval_iterations is None
        else config.target_eval_iterations
    )

    def sample(key, env_params, net_params, uniform, method) -> Batch:
        def policy_fn(p, obs):
            return distribution(net, p, obs, method.tanh_mean)

        return rollout(
            env,
            policy_fn,
            key,
            env_params,
            net_params,
            uniform,
            m,
            horizon,
            method.normalize_actions,
            config.unroll,
            config.draws_ahead,
        )

    def iteration(ls: LoopState, n, env_params, pretrained, method: M.MethodParams):
        key, k_eval, k_beh, k_roll = jax.random.split(ls.key, 4)
        if config.on_policy:
            beh = M.Behaviour(
                code=jnp.int32(CURRENT), net=ls.params, uniform_episodes=jnp.zeros(m, bool)
            )
        else:
            beh = behaviour_of(k_beh, ls, pretrained, method, m)
        batch = sample(k_roll, env_params, beh.net, beh.uniform_episodes, method)
        if not config.rollout_logp:
            batch = batch.replace(logp_net=None)  # batch_signal evaluates beh.net again
        batch_return = batch.rewards.sum(-1).mean()
        score = target_return(
            n,
            eval_until,
            config.iterations,
            beh.code,
            batch_return,
            lambda: sample(k_eval, env_params, ls.params, False, method),
        )
        sig = batch_signal(net, env, ls.params, beh, batch, ls.u, method, config.on_policy)
        objective = batch_objective(net, batch, sig, method)
        params, opt_state, info = learner.step(ls.params, ls.opt_state, objective, method)
        params, opt_state = keep_unless(
            n < method.active_iterations, (params, opt_state), (ls.params, ls.opt_state)
        )
        scores, used = M.update_scores(
            ls.scores, ls.used, batch_return + method.reuse_score_shift, beh.code
        )
        new_ls = ls.replace(
            params=params,
            opt_state=opt_state,
            episodes_seen=ls.episodes_seen + m,
            u=ls.u + method.du,
            psi=ls.psi * method.reuse_decay,
            scores=scores,
            used=used,
            key=key,
        )
        metrics = Metrics(
            avg_return=score,
            behaviour_return=batch_return,
            behaviour=beh.code,
            mean_weight_max=sig.weights.max(),
            episode_length=batch.mask.sum(-1).mean(),
            grad_norm=info.grad_norm,
            ess=M.effective_sample_size(sig.ratio, batch.mask),
            finite=all_finite(score, params),
        )
        return new_ls, metrics

    def init(key: jax.Array, pretrained, method: M.MethodParams) -> LoopState:
        k_init, k_relax, k_loop = jax.random.split(key, 3)

        def fresh_init(k):
            return init_params(net, k, env.obs_size, method.xavier_init, method.init_log_std)

        if config.on_policy:  # a fresh policy, never relaxed
            params = relaxed = fresh_init(k_init)
        else:
            # two calls, not one vmapped over both keys: the same numbers and 80 fewer
            # kernels, but kernels of a higher rank, measured slower to compile on CPU
            # (benchmarks/results/speed/compile-cpu.md)
            fresh = fresh_init(k_init)
            params = jax.tree.map(
                lambda pre, fr: jnp.where(method.init_from_pretrained > 0.5, pre, fr),
                pretrained,
                fresh,
            )
            relaxed = fresh_init(k_relax)
        ls = LoopState(
            params=params,
            opt_state=learner.init(params),
            relaxed_net=relaxed,
            episodes_seen=jnp.float32(0.0),
            u=method.u0.astype(jnp.float32),
            psi=method.reuse_prob.astype(jnp.float32),
            scores=jnp.zeros(2, jnp.float32),
            used=jnp.zeros(2, jnp.float32),
            key=k_loop,
        )
        return ls

    return Loop(init, iteration)


def make_adapt(config: TrainConfig):
    """Build the pure adaptation function for ``config``.

    Returns:
      ``adapt(key, env_params, pretrained, method) -> (final_params, Metrics)``:
      ``pretrained`` is a policy pytree (theta*_{t-1}; ignored when
      ``method.init_from_pretrained == 0``), ``method`` a ``MethodParams``.
    """
    loop = make_loop(config)

    def adapt(key: jax.Array, env_params, pretrained, method: M.MethodParams):
        ls, metrics = jax.lax.scan(
            lambda c, n: loop.step(c, n, env_params, pretrained, method),
            loop.init(key, pretrained, method),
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
