set -x
# Usage: bash benchmarks/results/mujoco-cpu-20changes/run-halfcheetah-mujoco41.sh
#   (after run-halfcheetah-paper-iw.sh, from a checkout whose .venv is built; writes to
#   /tmp/hc-41, then copies what is committed into halfcheetah-paper-iw/mujoco-4.1/).
# CPU, session 27 (2026-12-21), code of commit 21e8276, this Intel Xeon. One factor:
# run-halfcheetah-paper-iw.sh's Pretrained did not repeat session 13's run for run
# (iteration 0 differs by up to 4.8 on a change), and the MuJoCo version differs: 4.1.0 in
# session 13's log, 4.2.0 in this .venv (pyproject asks mujoco>=3.3). The same command,
# Pretrained only, with mujoco / mujoco-mjx / mujoco-core 4.1.0 ahead on PYTHONPATH.
W=/tmp/hc-41
mkdir -p $W
.venv/bin/pip download -q --no-deps -d $W/whl mujoco==4.1.0 mujoco-mjx==4.1.0 mujoco-core==4.1.0 mujoco-studio==4.1.0
.venv/bin/pip install -q --no-deps --target $W/site $W/whl/*.whl
( time PYTHONPATH=$W/site .venv/bin/python -m irljax run halfcheetah --profiles paper --methods pretrained \
    --changes 10 --seeds 1 --iterations 30 --pretrain-iterations 80 --lr-grid none --no-latency \
    --out $W/halfcheetah ) > $W/log-halfcheetah.txt 2>&1
D=benchmarks/results/mujoco-cpu-20changes; N=$D/halfcheetah-paper-iw/mujoco-4.1
mkdir -p $N && cp $W/halfcheetah/{manifest.json,summary.json,tables.md} $N/
gzip -9 -n -c $W/halfcheetah/runs.csv > $N/runs.csv.gz
cp $W/log-halfcheetah.txt $N/
.venv/bin/python $D/reacher-prpg-paper-5seeds/iteration0.py $N/runs.csv.gz $D/mujoco/halfcheetah/runs.csv.gz \
  --profile paper > $N/iteration0-vs-s13.txt
.venv/bin/python $D/reacher-prpg-paper-5seeds/iteration0.py $N/runs.csv.gz $D/halfcheetah-paper-iw/halfcheetah/runs.csv.gz \
  > $N/iteration0-vs-4.2.txt
.venv/bin/python benchmarks/paired.py $W/halfcheetah --profile paper --also $D/mujoco/halfcheetah@s13 \
  --also $D/halfcheetah-paper-iw/halfcheetah@m42 \
  --pairs "pretrained:pretrained@s13,pretrained:pretrained@m42,pretrained@m42:pretrained@s13" --out $N/paired.md
