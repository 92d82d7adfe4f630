cd /work/main; export PYTHONPATH=$PWD IRLJAX_CACHE_DIR=/tmp/ab/cache
A="--scale paper --profiles public-code --suites nav-I --no-latency --quiet --iterations 3 --pretrain-iterations 2"
for rep in 0 1; do
  rm -rf /tmp/ab/n-$rep
  .venv/bin/python -m irljax bench $A --out /tmp/ab/n-$rep > /tmp/ab/nlog-$rep 2>&1
done
echo done > /tmp/ab/DONE2
