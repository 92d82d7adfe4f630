set -x
cd /tmp/cpuw
# CPU, session 22 (2026-12-20), code of commit 965683b (Intel Xeon, AVX-512, as sessions
# 20-21's). Proposed and the authors' IW on Reacher I from session 20's pretrained
# policies (the PRPG sweep of run-prpg-paper-5seeds.sh, committed as
# reacher-I/pretrain.tar.gz): restored into the new folder, loaded, not retrained
# (summary.json: pretrain_seconds_this_session 0). As run: 19:35-20:08 UTC, alone.
mkdir -p /tmp/pp1/reacher-I
tar -C /tmp/pp1/reacher-I -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-I/pretrain.tar.gz
( time .venv/bin/python -m irljax run reacher-I --profiles paper --methods proposed,proposed-ref \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/pp1/reacher-I ) \
  > /tmp/pp1/log-reacher-I-proposed.txt 2>&1
