while pgrep -f /tmp/cm20/run.sh >/dev/null; do sleep 20; done
cd /tmp/cpuw2
B=".venv/bin/irljax run hopper-released --profiles public-code --methods pretrained,proposed --changes 20 --seeds 1 --iterations 30 --pretrain-iterations 80 --quiet"
date
( time $B --set iw_invert=0 --out /tmp/hr/hopper-released-iwinv0 ) > /tmp/hr/inv0.log 2>&1
date
( time $B --set iw_invert=1 --out /tmp/hr/hopper-released-iwinv1 ) > /tmp/hr/inv1.log 2>&1
date
