#!/bin/bash
# run.sh NAME SEED [--set k=v ...]: one 1.5M-step drive training of the default preset with overrides
name=$1; seed=$2; shift 2
cd /work/exp/drive3
LD_LIBRARY_PATH=$PWD/lib ./hsac train --env drive --seed $seed --quiet --set threads=1 --set checkpoint_every_s=240 "$@" --out $name-s$seed > $name-s$seed.log 2>&1
