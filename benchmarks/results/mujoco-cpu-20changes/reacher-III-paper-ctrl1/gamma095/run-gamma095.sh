set -x
while pgrep -f "bash /tmp/pdiag/run.sh" >/dev/null; do sleep 10; done
cd /tmp/cpuw
# CPU, session 19 (2026-12-20), code of commit ca83ee7: `paper` with public-code's gamma (0.95; gamma 0.99 makes pretraining diverge at ctrl_cost 1), then ctrl_cost 1 vs the profile's 0.01 -- one factor; 4 changes x 2 seeds (reduced); ran beside the Type II five-seed run
run() { tag=$1; shift; ( time .venv/bin/python -m irljax run reacher-III --profiles paper --methods pretrained,proposed,proposed-ref --changes 4 --seeds 2 --quiet --iterations 500 --pretrain-iterations 500 --set gamma=0.95 "$@" --out /tmp/pg/$tag/reacher-III ) > /tmp/pg/log-$tag.txt 2>&1; }
run g95-ctrl1 --env-set ctrl_cost=1
run g95
