#!/bin/bash
# evallast.sh RUN [PATHS]: the last 3 checkpoints of RUN on generated paths (default 100-199)
# (the per-* runs were made by the binary before 795b00a, whose drive state is one double shorter)
run=$1; paths=${2:-100-199}
bin=/work/exp/drive3/hsac; lib=/work/exp/drive3/lib
case $run in per-*) bin=/work/exp/drive2/hsac; lib=/work/exp/drive2/lib;; esac
for c in $(ls $run/checkpoints/ckpt-*.bin | sort -t- -k3 -n | tail -3); do
  LD_LIBRARY_PATH=$lib $bin eval --checkpoint $c --paths $paths --json 2>/dev/null | /work/exp/drive3/summ.py "$run $(basename $c .bin)"
done
