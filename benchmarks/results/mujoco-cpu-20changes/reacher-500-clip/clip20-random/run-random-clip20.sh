set -x
while pgrep -f "out /tmp/r3p/reacher-III" >/dev/null; do sleep 20; done
cd /tmp/cpuw
for s in reacher-III reacher-II; do
( time .venv/bin/python -m irljax run $s --profiles public-code --methods random --changes 20 --seeds 1 --quiet --iterations 500 --pretrain-iterations 500 --set max_grad_norm=20 --out /tmp/rb/$s ) > /tmp/rb/log-$s.txt 2>&1
done
# Before reacher-II started, its pretraining was copied in from session 15's bounded
# Reacher II folder (the same code_version 0.1.0+b8b861ecf22a, changes and keys):
#   mkdir -p /tmp/rb/reacher-II && cp -r /tmp/clip2/reacher-II/pretrain /tmp/rb/reacher-II/
# (Random does not use the pretrained policies; the sweep pretrained for every suite until commit 01c2fcd, session 17.)
