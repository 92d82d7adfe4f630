"""The MuJoCo suites' method tables per profile (issue 11): what runs, what is an alias,
the released Hopper reward, and navigation left as it was. No compiling."""

import pytest

from irljax import methods as M
from irljax import profiles as P
from irljax.plan import pretrain_lengths, profile_change_params, variants
from irljax.suites import MUJOCO_SUITES, NAV_METHODS, REF_METHODS, REF_PROFILES, get_suite


def test_public_code_runs_pr_and_iw_once_as_their_aliases():
    s = get_suite("reacher-I", profiles=("public-code", "paper"))
    assert s.aliases("public-code") == {"pr": "pretrained", "iw": "proposed"}
    assert s.profile_methods("public-code") == ("random", "pretrained", "prpg", "proposed")
    assert s.aliases("paper") == {}
    assert s.profile_methods("paper") == (
        "random",
        "pretrained",
        "prpg",
        "proposed",
        "pr",
        "iw",
        "proposed-ref",
    )
    labels = [(v.profile, v.label) for v in variants(s)]
    assert len(labels) == len(set(labels)) == 11
    assert s.runs == 11 * 20 * 5


def test_paper_profile_is_the_paper_as_printed_on_mujoco():
    for suite in ("reacher-I", "hopper"):
        s = get_suite(suite)
        prof = P.get_profile("paper", s.suite_kind)
        v = P.method_values(prof, suite, "proposed", s.suite_kind)
        assert v["relaxed_episodes"] == 200.0  # k = 200 (Sec. IV-C)
        assert v["relax_kind"] == M.RELAX_UNIFORM and v["weight_kind"] == M.WEIGHT_IW
        assert v["lr"] == 0.01 and v["adam"] == 0.0 and v["baseline"] == 0.0
        assert s.batch_episodes == 50  # m = 50
        from irljax.train import make_env

        assert make_env(s.env).horizon == 100  # H = 100
        assert s.lr_grid == ()


def test_public_code_is_the_authors_code_on_mujoco():
    s = get_suite("hopper", profiles=("public-code", "paper"))
    prof = P.get_profile("public-code", "mujoco")
    v = P.method_values(prof, "hopper", "proposed", "mujoco")
    assert v["relaxed_episodes"] == 0.0 and v["weight_kind"] == M.WEIGHT_IW_REFERENCE
    assert v["iw_invert"] == 0.0  # IW_INV False on Hopper
    assert v["gamma"] == 0.95 and v["max_kl"] == 1e-3 and v["tanh_mean"] == 1.0
    r = P.method_values(P.get_profile("public-code", "mujoco-reacher"), "reacher-I", "proposed",
                        "mujoco-reacher")  # fmt: skip
    assert r["iw_invert"] == 1.0
    assert pretrain_lengths(s) == {p: 500 for p in s.profiles}
    assert get_suite("halfcheetah").iterations == 2000  # the authors' cheetah.sh


@pytest.mark.parametrize("profile", ["paper", "modern", "corrected"])
def test_proposed_ref_takes_the_authors_hopper_direction(profile):
    for suite, invert in (("hopper", 0.0), ("hopper-released", 0.0), ("swimmer", 1.0)):
        kind = get_suite(suite).suite_kind
        v = P.method_values(P.get_profile(profile, kind), suite, "proposed-ref", kind)
        assert v["iw_invert"] == invert and v["weight_kind"] == M.WEIGHT_IW_REFERENCE


def test_hopper_released_sets_the_released_reward_for_every_profile():
    s = get_suite("hopper-released", changes=2, profiles=("paper", "public-code"))
    prev, new = profile_change_params(s)
    assert prev.released_reward.tolist() == [1.0] * 4 == new.released_reward.tolist()
    s = get_suite("hopper", changes=2, profiles=("paper", "public-code"))
    assert profile_change_params(s)[1].released_reward.tolist() == [0.0] * 4
    assert "hopper-released" in P.describe("public-code", "mujoco")


def test_every_mujoco_suite_builds_its_variants():
    for name in MUJOCO_SUITES:
        s = get_suite(name, changes=1, seeds=1)
        assert variants(s) and pretrain_lengths(s)


def test_navigation_runs_every_method_name_as_before():
    s = get_suite("nav-I")
    assert s.aliases("public-code") == {}
    for p in s.profiles:
        want = tuple(m for m in NAV_METHODS if m not in REF_METHODS or p in REF_PROFILES)
        assert s.profile_methods(p) == want
