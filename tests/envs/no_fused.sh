#!/usr/bin/env bash
# The envs whose bits must follow the source carry no fused multiply-add: GCC 12's SLP vectoriser emits
# vfmaddsub in spite of -ffp-contract=off (envs/CMakeLists.txt). drive (built without SLP
# vectorisation) and platform (a bit-exact port) must have none; each member must be in the library.
# Usage: no_fused.sh path/to/libhsac_envs.a
set -uo pipefail
lib=$1
command -v objdump > /dev/null || { echo "FAIL: objdump not found"; exit 1; }
dump=$(objdump -d --no-show-raw-insn "$lib") || { echo "FAIL: objdump could not read $lib"; exit 1; }
fail=0
for m in drive.cpp.o platform.cpp.o; do
    read -r found fused < <(awk -v m="$m:" '
        /file format/ { cur = ($1 == m); if (cur) seen = 1 }
        cur && $2 ~ /^vf(n)?m(add|sub|addsub|subadd)/ { n++; if (n <= 3) print $0 > "/dev/stderr" }
        END { print seen + 0, n + 0 }' <<< "$dump")
    if [ "$found" != 1 ]; then
        echo "FAIL: $lib has no member $m"
        fail=1
    elif [ "$fused" != 0 ]; then
        echo "FAIL: $m has $fused fused multiply-add instructions (-ffp-contract=off not honoured)"
        fail=1
    fi
done
[ $fail = 0 ] && echo "no fused multiply-add in drive.cpp.o and platform.cpp.o"
exit $fail
