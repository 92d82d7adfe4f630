# Table IV, Reacher I-III, under `paper` at the authors' 500 / 500, 4 changes x 5
# seeds, every method that adapts a pretrained policy starting from the same policies,
# computed on this CPU (Intel Xeon, AVX-512; sessions 20-22): Pretrained and PRPG (one sweep),
# Proposed and the authors' IW (a second sweep, the first one's pretrain/ copied in), with
# session 20's Random (which pretrains nothing). Type I's first sweep is session 20's, its
# second session 22's; II and III are session 21's. Merged by `irljax report --also`, one
# folder per type. Run from the project root.
set -euo pipefail
D=benchmarks/results/mujoco-cpu-20changes
for t in ${TYPES:-I II III}; do
  .venv/bin/python -m irljax report $D/reacher-prpg-paper-5seeds/reacher-$t --out $D/table-iv/paper-5seeds-onecpu-$t \
    --also $D/reacher-prpg-paper-5seeds/reacher-$t-proposed --also $D/reacher-random-paper-5seeds/reacher-$t
done
