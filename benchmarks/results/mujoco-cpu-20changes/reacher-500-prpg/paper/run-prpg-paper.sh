set -x
cd /tmp/cpuw
B=".venv/bin/python -m irljax run"
A="--profiles paper --methods prpg --changes 10 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500"
# the pretrained policies of the `paper` 500 / 500 folders this column is paired with
# (same suite, profile, counts, changes), copied in, so that PRPG reuses the very
# theta*_{t-1} their Pretrained and Proposed started from (I and III: this code version;
# II: session 14's folder, code 0.1.0+a97ecd2091d6)
for x in I:r1p II:r2p III:r3p; do
  t=${x%%:*}; src=/tmp/${x##*:}/reacher-$t
  mkdir -p /tmp/prpg/paper/reacher-$t && cp -r $src/pretrain /tmp/prpg/paper/reacher-$t/
  ( time $B reacher-$t $A --out /tmp/prpg/paper/reacher-$t ) > /tmp/prpg/paper/log-reacher-$t.txt 2>&1
done
