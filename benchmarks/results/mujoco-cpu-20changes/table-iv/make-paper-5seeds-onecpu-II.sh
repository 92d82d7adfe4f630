# Table IV, Reacher II, under `paper` at the authors' 500 / 500, 4 changes x 5 seeds, every
# method on this CPU (Intel Xeon, AVX-512; sessions 20-21) and every method that adapts a
# pretrained policy from the same policies: Random (session 20), Pretrained and PRPG (one
# sweep, session 21), Proposed and the authors' IW (session 21, that sweep's pretrain/ copied
# in). Merged by `irljax report --also`. Run from the project root.
set -euo pipefail
D=benchmarks/results/mujoco-cpu-20changes
.venv/bin/python -m irljax report $D/reacher-prpg-paper-5seeds/reacher-II --out $D/table-iv/paper-5seeds-onecpu-II \
  --also $D/reacher-prpg-paper-5seeds/reacher-II-proposed --also $D/reacher-random-paper-5seeds/reacher-II
