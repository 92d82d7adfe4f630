"""benchmarks/mujoco_ratio.py: the training / raw ratio counts the target-evaluation
rollouts and falls back to a Reacher type's raw row."""

import json
import pathlib

import mujoco_ratio


def _suite(
    folder: pathlib.Path, name, env, rate, iterations, window, runs=180, chunk=180, chunks=1
):
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(
        json.dumps(
            {
                "suite": name,
                "runs": runs,
                "chunk_size": chunk,
                "chunks": chunks,
                "env_steps_per_second": rate,
                "device_kind": "NVIDIA H100",
            }
        )
    )
    cfg = {
        "env": env,
        "iterations": iterations,
        "batch_episodes": 50,
        "target_eval_iterations": window,
    }
    (folder / "manifest.json").write_text(json.dumps({"config": cfg}))


def test_ratio_counts_the_target_rollouts_and_uses_the_family_row(tmp_path):
    _suite(tmp_path / "hopper", "hopper", "hopper", 1.0e6, 100, 10)
    _suite(tmp_path / "reacher-II", "reacher-II", "reacher-II", 2.0e6, 500, 31, chunk=90, chunks=2)
    # 2 chunks of 100 rows for 180 runs: 20 padded rows stepped too
    _suite(
        tmp_path / "halfcheetah", "halfcheetah", "halfcheetah", 1.8e6, 100, 10, chunk=100, chunks=2
    )
    _suite(tmp_path / "swimmer", "swimmer", "swimmer", 1.0e6, 100, None)
    (tmp_path / "unfinished").mkdir()  # no summary: skipped
    raw = {
        "device": "gpu:NVIDIA H100",
        "batch": 9000,
        "horizon": 100,
        "results": [
            {"env": "hopper", "env_steps_per_s": 2.2e6},
            {"env": "reacher-I", "env_steps_per_s": 4.0e6},
            {"env": "halfcheetah", "env_steps_per_s": 4.4e6},
        ],
    }
    by = {r["suite"]: r for r in mujoco_ratio.rows(tmp_path, raw)}
    assert set(by) == {"hopper", "reacher-II", "swimmer", "halfcheetah"}
    assert abs(by["halfcheetah"]["sampled_env_steps_per_s"] - 1.8e6 * 1.1 * 200 / 180) < 1e-3
    assert abs(by["halfcheetah"]["ratio"] - 0.5) < 1e-9
    assert by["halfcheetah"]["batch_envs"] == 100 * 50
    assert abs(by["hopper"]["sampled_env_steps_per_s"] - 1.1e6) < 1e-3
    assert abs(by["hopper"]["ratio"] - 0.5) < 1e-9
    assert by["reacher-II"]["raw_env"] == "reacher-I"
    assert abs(by["reacher-II"]["ratio"] - 2.0e6 * 531 / 500 / 4.0e6) < 1e-9
    assert by["reacher-II"]["batch_envs"] == 90 * 50
    # no window recorded: every iteration scored the target policy again (E = J)
    assert by["swimmer"]["target_eval_iterations"] == 100
    assert by["swimmer"]["ratio"] is None and by["swimmer"]["raw_env"] is None
    text = mujoco_ratio.markdown(list(by.values()), raw)
    assert (
        "| hopper | NVIDIA H100 | 180 | 9000 | 100 + 10 | 1.1e+06 | 2.2e+06 (hopper) | 0.50 |"
        in text
    )
