# Table IV (Reacher I-III) per profile at the authors' 500 / 500, each row from the
# committed folder that ran it (CPU, 2026-12-18 sessions 14-17), merged by
# `irljax report --also` (session 18). Run from the project root.
set -euo pipefail
D=benchmarks/results/mujoco-cpu-20changes
R=".venv/bin/python -m irljax report"
# public-code, no step bound (PRPG on Type III was not run unbounded)
$R $D/reacher-500 --out $D/table-iv/public-code \
  --also $D/reacher-500-prpg/reacher-I --also $D/reacher-500-prpg/reacher-II
# public-code, gradient norm bounded at 20 on Types II and III (Type I: no update of
# Random, Pretrained or Proposed reaches 20, session 16's above20.txt)
$R $D/reacher-500-clip/clip20 --out $D/table-iv/public-code-clip20 \
  --also $D/reacher-500-clip/clip20-random --also $D/reacher-500/reacher-I \
  --also $D/reacher-500-prpg/reacher-I --also $D/reacher-500-prpg/reacher-II-clip20 \
  --also $D/reacher-500-prpg/reacher-III-clip20
# paper (10 changes per type)
$R $D/reacher-500-paper --out $D/table-iv/paper --also $D/reacher-500-prpg/paper
