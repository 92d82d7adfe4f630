set -x
cd /tmp/cpuw
# CPU, session 24 (2026-12-21), code of commit fcfb0c0 (Intel Xeon, AVX-512, as sessions
# 20-23's). Session 23's one-factor test of Pretrained's learning rate under `paper`
# (run-pretrained-lr.sh, Types I and II) on Type III: Pretrained at lr 0.03 and 0.05 (the
# best stable lr on I and on II) beside lr 0.01 (a check: equals session 21's Pretrained
# run for run), from the committed pretrained policies (restored, loaded, not retrained).
mkdir -p /tmp/plr/reacher-III
tar -C /tmp/plr/reacher-III -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-III/pretrain.tar.gz
( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained --lr-grid 0.03,0.05 \
    --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 --out /tmp/plr/reacher-III ) \
  > /tmp/plr/log-reacher-III-lr.txt 2>&1
# analysis (from the project root, after the run; D below, the folder copied as committed)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds; N=$D/reacher-III-lr
mkdir -p $N && cp /tmp/plr/reacher-III/{fig9.png,manifest.json,summary.json,tables.md} $N/
gzip -9 -n -c /tmp/plr/reacher-III/runs.csv > $N/runs.csv.gz; optipng -quiet -o2 -strip all $N/fig9.png
P="pretrained@lr=0.03:pretrained,pretrained@lr=0.05:pretrained,pretrained@lr=0.05:pretrained@lr=0.03,proposed-ref@p:pretrained,proposed-ref@p:pretrained@lr=0.03,proposed-ref@p:pretrained@lr=0.05,pretrained:pretrained@s21"
for BR in "" --by-run; do
  .venv/bin/python benchmarks/paired.py $N --profile paper $BR --also $D/reacher-III-proposed@p \
    --also $D/reacher-III@s21 --pairs "$P" --out $D/paired-III-lr${BR:+-by-run}.md
done
# the diverged runs: first non-finite return, largest finite gradient norm before it
.venv/bin/python - > $D/diverged-lr-III.txt <<'PY'
import pandas as pd
D = "benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds"
for f in ["reacher-III-lr", "reacher-III-proposed"]:
    x = pd.read_csv(f"{D}/{f}/runs.csv.gz")
    for (m, c, s), g in x[x.diverged_run].groupby(["method", "change", "seed"]):
        print(f, m, f"change {c} seed {s}: first non-finite iteration", g[~g.finite].iteration.min(),
              f"largest finite grad norm {g[g.finite].grad_norm.max():.3g}")
PY
