set -x
cd /tmp/cpuw
for S in reacher-II reacher-III; do
B=".venv/bin/python -m irljax run $S --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 1 --quiet"
( time $B --iterations 100 --pretrain-iterations 200 --out /tmp/r2/$S/it100-pre200 ) > /tmp/r2/$S-a.log 2>&1
( time $B --iterations 100 --pretrain-iterations 500 --out /tmp/r2/$S/it100-pre500 ) > /tmp/r2/$S-b.log 2>&1
done
