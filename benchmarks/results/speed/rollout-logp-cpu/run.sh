cd /work/main; export PYTHONPATH=$PWD IRLJAX_CACHE_DIR=/tmp/ab/cache
A="--scale paper --profiles public-code --suites nav-I --no-latency --quiet --iterations 3 --pretrain-iterations 2"
for rep in 0 1 2; do
 for f in True False; do
  rm -rf /tmp/ab/o-$f-$rep
  /usr/bin/time -f "%e" -o /tmp/ab/wall-$f-$rep .venv/bin/python -m irljax bench $A --config rollout_logp=$f --out /tmp/ab/o-$f-$rep > /tmp/ab/log-$f-$rep 2>&1
 done
done
