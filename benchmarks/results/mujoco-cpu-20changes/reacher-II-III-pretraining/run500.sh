set -x
while pgrep -f /tmp/cm20/hc.sh >/dev/null; do sleep 20; done
cd /tmp/cpuw
for S in reacher-II reacher-III; do
B=".venv/bin/python -m irljax run $S --profiles public-code --methods random,pretrained,proposed --changes 4 --seeds 1 --quiet"
mkdir -p /tmp/r2/$S/it500-pre500 && cp -r /tmp/r2/$S/it100-pre500/pretrain /tmp/r2/$S/it500-pre500/
( time $B --iterations 500 --pretrain-iterations 500 --out /tmp/r2/$S/it500-pre500 ) > /tmp/r2/$S-c.log 2>&1
done
