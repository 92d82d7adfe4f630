set -x
cd /tmp/cpuw
B=".venv/bin/irljax run reacher-I --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 1 --quiet"
( time $B --iterations 100 --pretrain-iterations 200 --out /tmp/r1/it100-pre200 ) > /tmp/r1/a.log 2>&1
( time $B --iterations 100 --pretrain-iterations 500 --out /tmp/r1/it100-pre500 ) > /tmp/r1/b.log 2>&1
( time $B --iterations 500 --pretrain-iterations 500 --out /tmp/r1/it500-pre500 ) > /tmp/r1/c.log 2>&1
