# CPU, session 20 (2026-12-20, 13:41-14:16 UTC), this 2-core Sapphire Rapids-class Xeon (AVX-512).
# Session 17's Reacher I command (reacher-500-paper/run-reacher-I.sh) cut to one adaptation
# iteration, one factor at a time: code (a worktree at 8a128af, session 17's code_version
# b8b861ecf22a, against c56584d), MuJoCo (venvs that take .venv's packages but their own
# mujoco / mujoco-mjx: 4.1.0 / 4.1.0, 4.0.1 / 3.17.0), the CPU instruction set
# (XLA_FLAGS=--xla_cpu_max_isa=AVX2), the method set (Pretrained alone).
set -x
git worktree add -f /tmp/w17 8a128af --detach; git worktree add -f /tmp/cpuw c56584d --detach
for w in /tmp/w17 /tmp/cpuw; do ln -sf /work/main/.venv $w/.venv; done
for v in 4.1.0 4.0.1; do
  python3 -m venv /tmp/v$v
  echo /work/main/.venv/lib/python3.11/site-packages > /tmp/v$v/lib/python3.11/site-packages/base.pth
done
/tmp/v4.1.0/bin/pip install --no-deps mujoco==4.1.0 mujoco-core==4.1.0 mujoco-mjx==4.1.0
/tmp/v4.0.1/bin/pip install --no-deps mujoco==4.0.1 mujoco-core==4.0.1 mujoco-mjx==3.17.0
A="run reacher-I --profiles paper --changes 10 --seeds 1 --quiet --iterations 1 --pretrain-iterations 500"
M="--methods random,pretrained,proposed,proposed-ref"
(cd /tmp/w17 && .venv/bin/python -m irljax $A $M --out /tmp/bis/w17)
(cd /tmp/cpuw && .venv/bin/python -m irljax $A $M --out /tmp/bis/cpuw)
(cd /tmp/cpuw && /tmp/v4.1.0/bin/python -m irljax $A $M --out /tmp/bis/m4.1.0)
(cd /tmp/cpuw && /tmp/v4.0.1/bin/python -m irljax $A $M --out /tmp/bis/m4.0.1)
(cd /tmp/cpuw && XLA_FLAGS=--xla_cpu_max_isa=AVX2 .venv/bin/python -m irljax $A $M --out /tmp/bis/avx2)
(cd /tmp/cpuw && .venv/bin/python -m irljax $A --methods pretrained --out /tmp/bis/c10pre)
# copied here: gzip -c /tmp/bis/<n>/runs.csv > runs-<n>.csv.gz; each pretrain/ checkpoint's
# avg_return (irljax.store.load_tree) -> pretrain-curves-<n>.npz; then python compare.py > compare.txt
