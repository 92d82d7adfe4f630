# Table IV (Reacher I-III) under `paper` at the authors' 500 / 500, 4 changes x 5 seeds:
# Random (session 20, reacher-random-paper-5seeds/, this CPU; Random pretrains nothing,
# so its runs do not depend on the other folders' pretrained policies) merged with
# Pretrained, Proposed and the authors' IW of the five-seed folders (sessions 18-19) by
# `irljax report --also`. Run from the project root.
set -euo pipefail
D=benchmarks/results/mujoco-cpu-20changes
.venv/bin/python -m irljax report $D/reacher-random-paper-5seeds --out $D/table-iv/paper-5seeds \
  --also $D/reacher-I-paper-5seeds/reacher-I --also $D/reacher-II-paper-5seeds/reacher-II \
  --also $D/reacher-III-paper-5seeds/reacher-III
