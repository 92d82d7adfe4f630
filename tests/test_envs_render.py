"""brax HTML viewer output of MJX rollouts (envs.render.rollout_html)."""

import base64
import json
import re
import zlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import envs
from envs.render import params_mj_model, rollout_html


def _system_json(html: str) -> dict:
    """The trajectory JSON that brax's template embeds (base64 of zlib)."""
    b64 = re.search(r'var system = "([A-Za-z0-9+/=]+)"', html).group(1)
    return json.loads(zlib.decompress(base64.b64decode(b64)))


def test_rollout_html_of_three_reacher_steps(tmp_path):
    env = envs.make("reacher-I")
    p = env.default_params().replace(target=jnp.array([0.12, 0.08]))

    def rollout(key):
        _, state = env.reset(key, p)

        def body(s, a):
            s = env.step(key, s, a, p)[1]
            return s, s

        return jax.lax.scan(body, state, jnp.ones((3, 2)))[1]

    states = jax.jit(rollout)(jax.random.key(0))
    out = rollout_html("reacher-I", p, states, tmp_path / "sub" / "reacher.html")
    html = out.read_text()
    assert out == tmp_path / "sub" / "reacher.html"
    assert html.lstrip().startswith("<!DOCTYPE html>") and 'id="brax-viewer"' in html
    d = _system_json(html)
    assert len(d["states"]["x"]) == 3
    assert set(d["geoms"]) >= {"body0", "body1", "fingertip", "target"}
    # Link poses are MuJoCo's forward kinematics of each step's qpos.
    mj, data = env.mj_model, mujoco.MjData(env.mj_model)
    tip = mj.body("fingertip").id - 1  # brax links skip the world body
    for x, q in zip(d["states"]["x"], np.asarray(states.data.qpos), strict=True):
        data.qpos[:] = q
        mujoco.mj_kinematics(mj, data)
        np.testing.assert_allclose(x["pos"], data.xpos[1:], atol=1e-6)
        np.testing.assert_allclose(x["rot"], data.xquat[1:], atol=1e-6)
    np.testing.assert_allclose(d["states"]["x"][0]["pos"][mj.body("target").id - 1][:2], p.target)
    pos = np.asarray(d["states"]["x"][-1]["pos"])
    assert np.linalg.norm(pos[tip] - pos[mj.body("body1").id - 1]) == pytest.approx(0.11)
    assert not np.allclose(d["states"]["x"][0]["pos"], pos)  # the arm moved


def test_rollout_html_draws_the_params_physics_and_checks_inputs(tmp_path):
    env = envs.make("reacher-II")
    p = env.default_params().replace(link0_radius=jnp.float32(0.006))
    mj = params_mj_model(env, p)
    link0 = mj.geom("link0").id
    assert mj.geom_size[link0, 0] == pytest.approx(0.006)
    assert env.mj_model.geom_size[link0, 0] == pytest.approx(0.01)  # the env's is untouched
    qpos = np.zeros((2, env.mj_model.nq))
    d = _system_json(rollout_html("reacher-II", p, qpos, tmp_path / "r.html").read_text())
    sizes = [g["size"][0] for g in d["geoms"]["body0"]]
    assert sizes == pytest.approx([0.006])
    with pytest.raises(ValueError, match=r"qpos of shape \[T, 4\]"):
        rollout_html("reacher-II", p, np.zeros((2, 3)), tmp_path / "x.html")
    with pytest.raises(envs.EnvParamsError, match="link0_radius"):
        rollout_html("reacher-II", p.replace(link0_radius=jnp.float32(-1.0)), qpos, tmp_path / "y")
    with pytest.raises(ValueError, match="MJX"):
        rollout_html("nav-I", envs.make("nav-I").default_params(), qpos, tmp_path / "z")
