#!/usr/bin/env bash
# cmake --install into a temporary prefix, then the examples/ game loop built against the installed
# package twice (find_package(hsac CONFIG) and pkg-config), run on a trained policy: its return equals
# hsac eval --policy's on the same protocol, bit for bit. The installed hsac runs from the prefix.
# Usage: install_consume.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1
src=$2
dir=$(mktemp -d /tmp/hsac_install_XXXXXX)
trap 'rm -rf "$dir"' EXIT
fail() {
    echo "FAIL: $*"
    exit 1
}
cmake --install "$build" --prefix "$dir/prefix" > "$dir/install.out" 2>&1 || fail "install: $(tail -3 "$dir/install.out")"
for f in include/hsac/policy.h include/hsac/env.h bin/hsac; do
    [ -e "$dir/prefix/$f" ] || fail "the install has no $f"
done
hsac=$dir/prefix/bin/hsac
"$hsac" --help > /dev/null || fail "the installed hsac does not run"
"$hsac" train --env platform --set total_env_steps=2000 --set warmup_steps=500 --set learning_starts=500 \
    --set final_eval_episodes=300 --quiet --out "$dir/run" > "$dir/train.out" 2>&1 || fail "train: $(tail -3 "$dir/train.out")"
"$hsac" export --checkpoint "$dir/run/checkpoints/latest.bin" --out "$dir/p.hsac" > /dev/null || fail "export"
"$hsac" eval --policy "$dir/p.hsac" --json > "$dir/eval.out" || fail "eval"
"$hsac" eval --policy "$dir/p.hsac" --episodes 77 --seed 5 --json > "$dir/eval2.out" || fail "eval 2"
cmake -S "$src/examples" -B "$dir/example" -G Ninja -DCMAKE_PREFIX_PATH="$dir/prefix" > "$dir/cfg.out" 2>&1 ||
    fail "configure the example: $(tail -5 "$dir/cfg.out")"
cmake --build "$dir/example" > "$dir/build.out" 2>&1 || fail "build the example: $(tail -5 "$dir/build.out")"
libdir=$(dirname "$(find "$dir/prefix" -name 'libhsac_policy.so' | head -1)")
PKG_CONFIG_PATH=$libdir/pkgconfig pkg-config --exists hsac || fail "pkg-config finds no hsac"
# shellcheck disable=SC2046
cc -std=c99 -Wall -Wextra -Werror -o "$dir/game_loop_pc" "$src/examples/game_loop.c" \
    $(PKG_CONFIG_PATH=$libdir/pkgconfig pkg-config --cflags --libs hsac) || fail "the pkg-config build"
compare() {  # compare EVAL_JSON_FILE GAME_LOOP_OUTPUT
    /usr/bin/python3 - "$1" "$2" <<'PY'
import json, sys
e = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
g = sys.argv[2].split()
ret, succ = float(g[g.index("return") + 1].rstrip(",")), int(g[g.index("episodes,") - 1])
ok = ret == e["eval_return_mean"] and succ == e["episodes"]
print(("same" if ok else "DIFFERENT") + f": game loop {ret!r} over {succ}, hsac eval {e['eval_return_mean']!r} over {e['episodes']}")
sys.exit(0 if ok else 1)
PY
}
out=$("$dir/example/game_loop" "$dir/p.hsac") || fail "game_loop exited $?"
compare "$dir/eval.out" "$out" || fail "the CMake-built game loop's return differs"
out=$(LD_LIBRARY_PATH=$libdir "$dir/game_loop_pc" "$dir/p.hsac" 77 5) || fail "game_loop_pc exited $?"
compare "$dir/eval2.out" "$out" || fail "the pkg-config-built game loop's return differs"
# a drive policy trained with env options: the game loop sets them from the policy (hsac_env_set_option
# with hsac_policy_env_options), or the crash price makes its return differ from hsac eval's
"$hsac" train --env drive --set total_env_steps=1200 --set warmup_steps=600 --set learning_starts=600 --set buffer=2000 \
    --set eval_every=0 --set final_eval_episodes=8 --set env.crash_penalty=-20 --set env.lookahead_past_end=1 \
    --quiet --out "$dir/drive" > "$dir/drive.out" 2>&1 || fail "train drive: $(tail -3 "$dir/drive.out")"
"$hsac" export --checkpoint "$dir/drive/checkpoints/latest.bin" --out "$dir/d.hsac" > /dev/null || fail "export drive"
"$hsac" eval --policy "$dir/d.hsac" --episodes 8 --seed 3 --json > "$dir/eval3.out" || fail "eval drive"
out=$(LD_LIBRARY_PATH=$libdir "$dir/game_loop_pc" "$dir/d.hsac" 8 3) || fail "game_loop_pc on drive exited $?"
compare "$dir/eval3.out" "$out" || fail "the game loop's drive return differs (env options not applied?)"
echo "install_consume: ok"
