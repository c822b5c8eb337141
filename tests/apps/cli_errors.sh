#!/usr/bin/env bash
# Bad input gets a message naming the problem and exit code 2, and writes nothing.
# Usage: cli_errors.sh path/to/hsac
set -uo pipefail
hsac=$1
dir=$(mktemp -d /tmp/hsac_cli_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail=0
expect() {  # expect "what it must say" command...
    local want=$1
    shift
    local out rc
    out=$("$@" 2>&1)
    rc=$?
    if [ $rc -ne 2 ] || ! grep -q -- "$want" <<<"$out"; then
        echo "FAIL (rc $rc): $* -> $out"
        fail=1
    fi
}
expect "unknown config key 'nope'" "$hsac" train --env platform --set nope=1 --out "$dir/a"
expect "key 'gamma'" "$hsac" train --env platform --set gamma=2 --out "$dir/a"
expect "not one of" "$hsac" train --env platform --set weighting=best --out "$dir/a"
expect "unknown environment 'chess'" "$hsac" train --env chess --out "$dir/a"
expect "unknown preset" "$hsac" train --env goal --preset fastest --out "$dir/a"
expect "unknown option '--sed'" "$hsac" train --sed 3
expect "is not an integer" "$hsac" train --seed x
echo '{"gamma": 0.9, "batch": "big"}' > "$dir/bad.json"
expect "key 'batch'" "$hsac" train --env platform --config "$dir/bad.json" --out "$dir/a"
echo '{"gamma": 0.9,' > "$dir/broken.json"
expect "broken.json" "$hsac" train --env platform --config "$dir/broken.json" --out "$dir/a"
echo '{"env": "goal"}' > "$dir/other.json"
expect "written for env" "$hsac" train --env platform --config "$dir/other.json" --out "$dir/a"
expect "no checkpoint" "$hsac" train --resume "$dir/none"
head -c 100 /dev/urandom > "$dir/garbage.bin"
expect "wrong magic" "$hsac" eval --checkpoint "$dir/garbage.bin"
expect "cannot open" "$hsac" eval --checkpoint "$dir/missing.bin"
expect "no run directory '$dir/none'" "$hsac" plot "$dir/none"
expect "RUN_DIR is required" "$hsac" plot
expect "no $dir/metrics.csv" "$hsac" plot "$dir"
mkdir "$dir/run"
printf 'env_steps,alpha_d\n1000,0.1,7\n' > "$dir/run/metrics.csv"
expect "run/metrics.csv: line 2" "$hsac" plot "$dir/run"
# a diverging run (issue 13's settings) stops with exit 3, naming the update and the quantity
out=$("$hsac" train --env pendulum --set lr_critic=1 --set lr_actor=1 --set reward_scale=1e9 --set gamma=1 \
    --set tau=1 --set total_env_steps=4000 --quiet --out "$dir/div" 2>&1)
rc=$?
if [ $rc -ne 3 ] || ! grep -q "hsac train: diverged: .* at update [0-9]* (env steps [0-9]*)" <<<"$out"; then
    echo "FAIL (rc $rc): a diverging run -> $out"
    fail=1
fi
[ ! -e "$dir/div/summary.json" ] || { echo "FAIL: a diverged run wrote summary.json"; fail=1; }
[ ! -e "$dir/run/plot.svg" ] || { echo "FAIL: a refused plot wrote plot.svg"; fail=1; }
[ ! -e "$dir/a" ] || { echo "FAIL: a refused run created its directory"; fail=1; }
# a run directory is locked while it trains: a second train or resume in it is refused by name
"$hsac" train --env platform --quiet --set total_env_steps=100000000 --set checkpoint_every=100 \
    --out "$dir/busy" > /dev/null 2>&1 &
busy=$!
for _ in $(seq 1 2000); do [ -f "$dir/busy/checkpoints/latest.bin" ] && break; sleep 0.01; done
expect "another hsac train is running in '$dir/busy'" "$hsac" train --env platform --out "$dir/busy"
expect "another hsac train is running in '$dir/busy'" "$hsac" train --resume "$dir/busy"
kill -9 "$busy" 2>/dev/null
wait "$busy" 2>/dev/null
# ... and free again once it is gone (its checkpoint stays: a fresh run there is refused for that)
expect "already holds a run" "$hsac" train --env platform --out "$dir/busy"
exit $fail
