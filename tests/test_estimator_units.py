"""Fast, hand-computed checks of every estimator piece (irljax.estimators), one behaviour
at a time; the tests ``make mutate`` runs its mutants against (no rollout, no training)."""

import jax.numpy as jnp
import numpy as np
import pytest

from irljax import estimators as E
from irljax import methods as M
from irljax.rollout import CURRENT, RELAXED_NET

RATIO_KINDS = (
    M.RATIO_TRUNCATED,
    M.RATIO_REFERENCE,
    M.RATIO_SELF_NORMALIZED,
    M.RATIO_PER_DECISION,
)


def _behaviour(code, m, uniform=False):
    return E.Behaviour(
        code=jnp.int32(code), net=None, uniform_episodes=jnp.full((m,), uniform, bool)
    )


@pytest.mark.parametrize("kind", RATIO_KINDS)
@pytest.mark.parametrize("clip", [0.5, 10.0])
def test_on_policy_ratio_is_exactly_one_for_every_kind(kind, clip):
    """CURRENT: ratio 1 everywhere, whatever the densities say (the reference kind's
    standardisation would give 0, a clip below 1 would give the clip)."""
    lp_t = jnp.log(jnp.array([[0.5, 0.2, 0.1], [0.3, 0.3, 0.9]]))
    lp_b = jnp.log(jnp.array([[0.4, 0.6, 0.1], [0.3, 0.1, 0.2]]))
    mask = jnp.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]])
    method = M.make_method("pr", ratio_kind=kind, ratio_clip=clip)
    ratio = E.importance_ratio(lp_t, lp_b, lp_b, mask, _behaviour(CURRENT, 2), method)
    assert np.array_equal(np.asarray(ratio), np.ones((2, 3)))
    # the same densities off-policy are not all ones: the test could fail
    off = E.importance_ratio(lp_t, lp_b, lp_b, mask, _behaviour(RELAXED_NET, 2), method)
    assert not np.allclose(np.asarray(off), 1.0)
