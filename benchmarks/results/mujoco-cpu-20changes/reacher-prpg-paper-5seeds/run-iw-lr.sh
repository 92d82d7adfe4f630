set -x
cd /tmp/cpuw2
# CPU, session 24 (2026-12-21), code of commit f8ebef1 (Intel Xeon, AVX-512, as sessions
# 20-23's). The other half of session 23's one-factor test (run-pretrained-lr.sh): there
# Pretrained at a larger lr closed most of the authors' IW's gain; here the authors' IW
# (proposed-ref) at half its lr, 0.005 (its weights' batch mean is about 2.25, so its step
# at 0.005 is about Pretrained's at 0.011; the estimate before the run: the gradient norms
# at iteration 0, measured at the end of this script, say 1.6x on I, 1.2x on II and 1.4x
# on III), beside lr 0.01 (a check: equals session 22's proposed-ref run for run), from
# the committed pretrained policies (restored, loaded, not retrained). As run: TYPES="I II" from 02:10 UTC, after run-pretrained-lr-III.sh had
# finished (a fresh clone's `.ci/run` ran beside Type II), then TYPES=III.
for T in ${TYPES:-I II}; do
  mkdir -p /tmp/iwlr/reacher-$T
  tar -C /tmp/iwlr/reacher-$T -xzf benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds/reacher-$T/pretrain.tar.gz
  ( time .venv/bin/python -m irljax run reacher-$T --profiles paper --methods proposed-ref --lr-grid 0.005 \
      --lr-methods proposed-ref --changes 4 --seeds 5 --quiet --iterations 500 --pretrain-iterations 500 \
      --out /tmp/iwlr/reacher-$T ) > /tmp/iwlr/log-reacher-$T-iw-lr.txt 2>&1
done
# analysis (from the project root, after the runs; D below, folders copied as committed;
# the report draws no Fig. 9 for a sweep without any of the paper's four methods)
D=benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds
for T in I II III; do S=s21; [ $T = I ] && S=s20; N=$D/reacher-$T-iw-lr
  mkdir -p $N && cp /tmp/iwlr/reacher-$T/{manifest.json,summary.json,tables.md} $N/
  gzip -9 -n -c /tmp/iwlr/reacher-$T/runs.csv > $N/runs.csv.gz
  G=0.02; [ $T = III ] && G=0.03
  P="proposed-ref@lr=0.005:proposed-ref,proposed-ref@lr=0.005:pretrained@$S,proposed-ref@lr=0.005:pretrained@g@lr=$G,proposed-ref:pretrained@$S,proposed-ref:proposed-ref@p"
  for BR in "" --by-run; do
    .venv/bin/python benchmarks/paired.py $N --profile paper $BR --also $D/reacher-$T-proposed@p \
      --also $D/reacher-$T@$S --also $D/reacher-$T-lr@g --pairs "$P" --out $D/paired-$T-iw-lr${BR:+-by-run}.md
  done
done
# the step: the same batch at iteration 0 (same returns), so the ratio of gradient norms is
# the ratio of the two methods' steps at the same lr on the same data
.venv/bin/python - > $D/step-ratio-iteration0.txt <<'PY'
import pandas as pd
D = "benchmarks/results/mujoco-cpu-20changes/reacher-prpg-paper-5seeds"
for t in ["I", "II", "III"]:
    a = pd.read_csv(f"{D}/reacher-{t}-iw-lr/runs.csv.gz")
    b = pd.read_csv(f"{D}/reacher-{t}/runs.csv.gz")
    a = a[(a.method == "proposed-ref") & (a.iteration == 0)].set_index(["change", "seed"])
    b = b[(b.method == "pretrained") & (b.iteration == 0)].set_index(["change", "seed"])
    assert (a.avg_return - b.avg_return).abs().max() < 1e-4, "not the same batch"
    r = a.grad_norm / b.grad_norm
    print(f"Type {t}: gradient norm at iteration 0, IW (reference code) / Pretrained, same batch:"
          f" median {r.median():.2f}, mean {r.mean():.2f}, range {r.min():.2f}-{r.max():.2f} (n = {len(r)})")
PY
