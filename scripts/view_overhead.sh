#!/usr/bin/env bash
# What watching costs the solver: steps per wall second of the same run
#   (a) `sph run --format none` (no page, no output),
#   (b) `sph view --exit-at-end` with no page open,
#   (c) `sph view` with a page that pulls frames as fast as they come (examples/view_client.rs),
#   (d) `sph view` with headless Chromium drawing the page (software WebGL: SwiftShader).
# Each REPEATS times, in turn; prints every run and the medians. Usage:
#   scripts/view_overhead.sh [SCENE] [STEPS] [THREADS] [REPEATS]
# On a machine without a GPU (d) also measures Chromium rendering WebGL on the CPU cores the
# solver needs; (c) is the server's own cost.
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-dam_break}; steps=${2:-1500}; threads=${3:-2}; repeats=${4:-3}
cargo build --release -q -p sph-cli --bin sph --example view_client
sph=target/release/sph; client=target/release/examples/view_client
port=$((20000 + RANDOM % 20000))
chromium_bin=$(command -v chromium || command -v chromium-browser || true)
rate_of_view() { grep -o '([0-9.]* steps/s' | tr -d '(' | cut -d' ' -f1; }
declare -A runs
for r in $(seq "$repeats"); do
    s=$(mktemp)
    "$sph" run "$scene" --steps "$steps" --threads "$threads" --format none --quiet --summary "$s"
    runs[run]+="$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['steps_per_s'])" "$s") "
    runs[view]+="$("$sph" view "$scene" --steps "$steps" --threads "$threads" --port $port --exit-at-end | rate_of_view) "
    out=$(mktemp)
    "$sph" view "$scene" --steps "$steps" --threads "$threads" --port $port --exit-at-end > "$out" &
    pid=$!; sleep 0.5
    "$client" 127.0.0.1:$port || true
    wait $pid; runs[client]+="$(rate_of_view < "$out") "
    if [ -n "$chromium_bin" ]; then
        "$sph" view "$scene" --steps "$steps" --threads "$threads" --port $port --exit-at-end > "$out" &
        pid=$!; sleep 0.5
        profile=$(mktemp -d)
        "$chromium_bin" --headless=new --no-sandbox --disable-gpu --use-gl=swiftshader \
            --enable-unsafe-swiftshader --no-first-run --disable-background-networking \
            --disable-component-update --disable-sync --user-data-dir="$profile" \
            --window-size=1000,700 --remote-debugging-port=0 "http://127.0.0.1:$port/" \
            >/dev/null 2>&1 &
        browser=$!
        wait $pid; kill $browser 2>/dev/null || true; wait $browser 2>/dev/null || true
        runs[chromium]+="$(rate_of_view < "$out") "
    fi
done
median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
base=$(echo "${runs[run]}" | median)
echo "scene $scene, $steps steps, $threads threads, $repeats repeats (steps per wall second)"
for k in run view client chromium; do
    [ -n "${runs[$k]:-}" ] || continue
    m=$(echo "${runs[$k]}" | median)
    printf '%-9s runs: %-40s median %8.1f  (%5.1f %% of sph run)\n' "$k" "${runs[$k]}" "$m" "$(python3 -c "print(100*$m/$base)")"
done
