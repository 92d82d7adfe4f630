set -x
cd /tmp/cpuw
# CPU, session 19: why `paper` cannot pretrain Reacher III at ctrl_cost 1 -- one factor of public-code's at a time (pretraining 500 iterations; adaptation 1 iteration only)
run() { tag=$1; shift; ( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained --changes 4 --seeds 1 --quiet --iterations 1 --pretrain-iterations 500 --env-set ctrl_cost=1 "$@" --out /tmp/pdiag/$tag ) > /tmp/pdiag/log-$tag.txt 2>&1; }
run tanh --set tanh_mean=1
run gamma --set gamma=0.95
run before --env-set reward_before_step=1
run base
