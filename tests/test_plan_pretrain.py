"""The pretraining program never samples the target policy twice (its batch is always
on-policy), and the summary's per-profile lr follows ``--set lr``."""

import dataclasses

import jax
import numpy as np
import pytest

from irljax import sweep
from irljax.plan import method_table, train_config
from irljax.suites import get_suite
from irljax.train import make_pretrain

SMALL = dict(horizon=5)


def _suite(**kw):
    return dataclasses.replace(
        get_suite("nav-I"),
        changes=1,
        seeds=1,
        iterations=2,
        pretrain_iterations=3,
        batch_episodes=3,
        methods=("random", "pretrained"),
        lr_grid=(),
        **kw,
    )


def test_pretraining_skips_the_second_rollout_with_the_same_numbers():
    suite = _suite(profiles=("paper", "public-code"))
    cfg = train_config(suite, pretrain=True, **SMALL)
    assert cfg.target_eval_iterations == 0
    _, scratch = method_table(suite)
    import envs

    prev, _ = envs.make("nav-I").sample_change(jax.random.key(3))
    outs = {}
    for window in (0, None):
        fn = jax.jit(
            jax.vmap(
                make_pretrain(cfg.replace(target_eval_iterations=window)), in_axes=(None, None, 0)
            )
        )
        params, met = fn(jax.random.key(1), prev, scratch)
        outs[window] = (jax.tree.leaves(params), np.asarray(met.avg_return))
    for a, b in zip(outs[0][0], outs[None][0], strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    np.testing.assert_array_equal(outs[0][1], outs[None][1])


def test_on_policy_pretraining_program_has_the_same_numbers():
    # the pretraining program leaves out the behaviour choice, the ratios and the relaxed
    # network (TrainConfig.on_policy); for scratch methods nothing changes, bit for bit
    suite = _suite(profiles=("paper", "public-code", "modern"))
    cfg = train_config(suite, pretrain=True, **SMALL)
    assert cfg.on_policy and not train_config(suite, **SMALL).on_policy
    _, scratch = method_table(suite)
    import envs

    prev, _ = envs.make("nav-I").sample_change(jax.random.key(3))
    outs = {}
    for on in (True, False):
        fn = jax.jit(jax.vmap(make_pretrain(cfg.replace(on_policy=on)), in_axes=(None, None, 0)))
        params, met = fn(jax.random.key(1), prev, scratch)
        outs[on] = jax.tree.leaves(params) + [met.avg_return, met.grad_norm, met.ess]
    for a, b in zip(outs[True], outs[False], strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_require_on_policy_names_what_is_not():
    import pytest

    from irljax.methods import method_values
    from irljax.plan import require_on_policy

    require_on_policy(method_values("scratch"), "x")
    with pytest.raises(ValueError, match="relaxed_episodes"):
        require_on_policy(method_values("proposed"), "nav-I paper pretraining")


def test_on_policy_is_refused_for_the_adaptation_program():
    # it would run every adaptation method as scratch without a word
    import pytest

    suite = _suite(profiles=("paper",))
    with pytest.raises(ValueError, match="pretraining program only"):
        train_config(suite, **SMALL, on_policy=True)
    assert not train_config(suite, pretrain=True, **SMALL, on_policy=False).on_policy


def test_summary_profile_lr_follows_a_method_override(tmp_path):
    # summary.json's profile_lr is sweep.profile_lr of the plan; planned, not run
    suite = _suite(profiles=("paper", "public-code"))
    ready = sweep._prepare(suite, tmp_path / "s", None, {"lr": 0.0123}, SMALL, None, None, None)
    assert sweep.profile_lr(ready.plan) == {"paper": 0.0123, "public-code": 0.0123}
    plain = sweep._prepare(suite, tmp_path / "t", None, None, SMALL, None, None, None)
    lrs = sweep.profile_lr(plain.plan)
    assert set(lrs) == {"paper", "public-code"} and 0.0123 not in lrs.values()


def test_target_eval_window_follows_prpg_decay():
    from irljax.plan import REUSE_NEGLIGIBLE, reuse_window

    for psi0, decay in ((1.0, 0.8), (1.0, 0.5), (0.3, 0.9)):
        n = reuse_window(psi0, decay)
        assert psi0 * decay**n < REUSE_NEGLIGIBLE <= psi0 * decay ** (n - 1)
    assert reuse_window(0.0, 0.8) == 0
    assert reuse_window(1.0, 1.0, iterations=77) == 77
    # the adaptation program of a locomotion suite (PRPG decay 0.5, k/m = 4 relaxed
    # iterations under `paper`) scores the target separately for 10 iterations, not 40
    hop = dataclasses.replace(get_suite("hopper"), profiles=("public-code", "paper"))
    assert train_config(hop).target_eval_iterations == 10
    nav = dataclasses.replace(get_suite("nav-I"), profiles=("public-code",))
    assert train_config(nav).target_eval_iterations == 31


def test_pretrain_rows_are_those_of_methods_using_the_old_policy(tmp_path):
    from irljax.plan import plan_suite, pretrain_chunk, pretrain_rows

    def rows(methods, profiles=("paper", "public-code"), change=None, **ov):
        suite = dataclasses.replace(_suite(profiles=profiles), changes=3, methods=methods)
        plan = plan_suite(suite, tmp_path / "x", None, ov or None, None, change, None)
        return pretrain_rows(plan).tolist(), pretrain_chunk(plan)

    assert rows(("random", "scratch")) == ([], 0)  # fresh starts, nothing reused
    assert rows(("random", "prpg"))[0] == list(range(6))  # PRPG reuses theta*_{t-1}
    assert rows(("random", "pretrained"), change=[1])[0] == [1, 4]
    assert rows(("random",), reuse_prob=0.5)[0] == list(range(6))  # --set reaches it


def test_pretrain_final_by_profile_is_the_overall_rule_per_profile():
    """summary.json's pretrain_final_return_by_profile: rows are profile-major; per profile
    the mean of the last 10 returns of its finite policies among the rows given, a profile
    with none left out."""
    from irljax.plan import pretrain_final_by_profile, pretrain_final_mean

    changes, iters = 3, 12
    curves = np.arange(2 * changes * iters, dtype=float).reshape(2 * changes, iters)
    curves[1, -1] = np.nan  # profile a, change 1: not finite
    got = pretrain_final_by_profile(["a", "b"], changes, curves)
    assert got["a"] == pretrain_final_mean(curves[[0, 2]])
    assert got["b"] == float(curves[3:, -10:].mean())
    # only the rows some run uses: profile a keeps change 1 alone (not finite), so it is
    # left out, not reported as None or NaN
    only = pretrain_final_by_profile(["a", "b"], changes, curves, rows=[1, 4])
    assert only == {"b": float(curves[4, -10:].mean())}


def test_env_set_sides_fix_one_side_of_every_change():
    """``prev.K`` / ``new.K`` set K on M_{t-1} / M_t only (a fixed change such as the
    authors' HalfCheetah demo's v_goal 1.0 -> 0.4); a plain key sets both; a sequence
    (no single change) refuses the prefixed form."""
    import numpy as np

    from irljax.plan import profile_change_params, require_no_sides
    from irljax.suites import get_suite

    suite = get_suite("nav-I", changes=3, seeds=1)
    prev0, new0 = profile_change_params(suite)
    prev, new = profile_change_params(
        suite, {"prev.square_goal_test": 1.0, "new.square_goal_test": 0.0}
    )
    assert np.all(np.asarray(prev.square_goal_test) == 1.0) and np.all(
        np.asarray(new.square_goal_test) == 0.0
    )
    # the other fields keep the sampled change
    np.testing.assert_array_equal(np.asarray(prev.goal), np.asarray(prev0.goal))
    np.testing.assert_array_equal(np.asarray(new.goal), np.asarray(new0.goal))
    _, both = profile_change_params(suite, {"square_goal_test": 1.0, "new.square_goal_test": 0.0})
    assert np.all(np.asarray(both.square_goal_test) == 0.0)  # the sided key wins on its side
    with pytest.raises(ValueError, match="no single change"):
        require_no_sides({"prev.square_goal_test": 1.0}, "a sequence")
    require_no_sides({"square_goal_test": 1.0}, "a sequence")
