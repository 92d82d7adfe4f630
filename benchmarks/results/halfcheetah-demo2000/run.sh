set -x
# Usage: bash benchmarks/results/halfcheetah-demo2000/run.sh
#   (from a checkout whose .venv is built; writes to /tmp/hc-demo2000, then copies what is
#   committed into benchmarks/results/halfcheetah-demo2000/).
# CPU, session 29 (2026-12-21; AMD EPYC, AVX-512). The authors' HalfCheetah demo trial as
# they ran it, one change x one seed: v_goal 1.0 -> 0.4, 2000 pretraining iterations
# (`public-code`'s own number), Random / Pretrained / Proposed adapted 100 iterations (theirs
# 2000: the demo's first 100 are the like-for-like window,
# benchmarks/results/authors-demo-curves/summary.md). Change 0 of
# benchmarks/results/demo-change/halfcheetah (the same keys, 80 pretraining iterations
# there): the one factor between the two is the pretraining length.
W=/tmp/hc-demo2000
N=benchmarks/results/halfcheetah-demo2000
mkdir -p $W
( time .venv/bin/python -m irljax run halfcheetah --profiles public-code \
    --methods random,pretrained,proposed --changes 1 --seeds 1 --iterations 100 \
    --lr-grid none --no-latency --env-set prev.v_goal=1.0 --env-set new.v_goal=0.4 \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1
bash benchmarks/keep_suite.sh $W/halfcheetah $N/halfcheetah
cp $W/log-halfcheetah.txt $N/
# the pretraining curves (the pretrain checkpoints under /tmp are not committed): 2000 here,
# 80 on the same change (../demo-change's run, its /tmp folder), and the comparison table
.venv/bin/python benchmarks/pretrain_curves.py $W/halfcheetah --out $N/pretrain-curves-2000.md
.venv/bin/python benchmarks/pretrain_curves.py /tmp/demo-change/halfcheetah --out $N/pretrain-curves-80.md
.venv/bin/python benchmarks/results/halfcheetah-demo2000/compare.py > $N/compare.md
