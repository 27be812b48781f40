#!/usr/bin/env bash
# Runs every libFuzzer target of tests/fuzz for a fixed time each (default 60 s), from the seed
# corpus with the target's dictionary, and fails on any crash, leak, timeout or sanitizer report.
# Configures and builds the clang fuzz build when it is missing. docs/fuzzing.md has the campaign.
#
# Usage: scripts/fuzz-smoke.sh [SECONDS_PER_TARGET] [TARGET...]
#   env BUILD_DIR (default build-fuzz), JOBS (parallel fuzz jobs, default 1),
#   KEEP_DIR (keep the grown corpora and crash artifacts there instead of a temp dir),
#   SKIP_BUILD=1 (run the executables already built), UNIT_TIMEOUT (seconds one input may take before
#   it counts as a hang, default 25; raise it for long campaigns on a loaded machine; libFuzzer's
#   slow-unit report uses the same bound, so an input is slow only when it nearly hangs),
#   FUZZ_SEED (libFuzzer's -seed; unset or 0: a random seed per run. scripts/test.sh sets 1, so the
#   test command's smoke is reproducible: the same seed replays the same mutations, up to coverage
#   differences from address layout, only further on a faster machine; a failure names the seed)
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=(kiln scene_json scene_txt gltf obj ply image)
BUILD=${BUILD_DIR:-$ROOT/build-fuzz}
JOBS=${JOBS:-1}

if [ ! -f "$BUILD/build.ninja" ]; then
    CC=clang CXX=clang++ cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DKILN_FUZZ=ON -DKILN_ENABLE_CUDA=OFF > /dev/null || exit 1
fi
if [ -z "${SKIP_BUILD:-}" ]; then
    cmake --build "$BUILD" --target "${TARGETS[@]/#/kiln_fuzz_}" -j"$(nproc)" > /dev/null || {
        echo "fuzz-smoke: build failed"; exit 1; }
fi

WORK=${KEEP_DIR:-$(mktemp -d)}
mkdir -p "$WORK"
[ -z "${KEEP_DIR:-}" ] && trap 'rm -rf "$WORK"' EXIT
fail=0
parallel=()
[ "$JOBS" -gt 1 ] && parallel=(-jobs="$JOBS" -workers="$JOBS")
printf '%-11s %6s %12s %9s %7s %7s  %s\n' target secs execs exec/s cov ft result
for t in "${TARGETS[@]}"; do
    corpus="$WORK/$t/corpus"
    mkdir -p "$corpus" "$WORK/$t/tmp"
    cp -n "$ROOT/tests/fuzz/corpus/$t/"* "$corpus/" 2>/dev/null
    dict=()
    [ -f "$ROOT/tests/fuzz/dict/$t.dict" ] && dict=(-dict="$ROOT/tests/fuzz/dict/$t.dict")
    log="$WORK/$t/fuzz.log"
    # TMPDIR: the mesh targets write their input to a scratch file there.
    TMPDIR="$WORK/$t/tmp" LSAN_OPTIONS="suppressions=$ROOT/tests/fuzz/lsan.supp" \
        UBSAN_OPTIONS=print_stacktrace=1 "$BUILD/tests/fuzz/kiln_fuzz_$t" "${dict[@]}" -max_total_time="$SECONDS_PER_TARGET" \
        -timeout="${UNIT_TIMEOUT:-25}" -report_slow_units="${UNIT_TIMEOUT:-25}" -rss_limit_mb=2048 -malloc_limit_mb=2048 -print_final_stats=1 "${parallel[@]}" \
        -seed="${FUZZ_SEED:-0}" \
        -artifact_prefix="$WORK/$t/" "$corpus" \
        "$ROOT/tests/fuzz/regressions/$t" > "$log" 2>&1
    rc=$?
    [ "$JOBS" -gt 1 ] && cat fuzz-*.log >> "$log" 2>/dev/null && rm -f fuzz-*.log
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | awk '{s+=$2} END {print s+0}')
    rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | awk '{s+=$2} END {print s+0}')
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | awk '{print $2}')
    ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | awk '{print $2}')
    result=ok
    if [ $rc -ne 0 ] || ls "$WORK/$t/" | grep -qE '^(crash|leak|timeout|oom|slow-unit)-'; then
        result="FAIL (rc $rc): $(ls "$WORK/$t/" | grep -E '^(crash|leak|timeout|oom)-' | head -3 | tr '\n' ' ')"
        grep -m5 -E 'ERROR|SUMMARY|finding|runtime error' "$log" | sed 's/^/    /'
        fail=1
    fi
    printf '%-11s %6s %12s %9s %7s %7s  %s\n' "$t" "$SECONDS_PER_TARGET" "$execs" "$rate" "${cov:-?}" "${ft:-?}" "$result"
done
[ -n "${KEEP_DIR:-}" ] && echo "fuzz-smoke: corpora, logs and artifacts kept in $WORK"
exit $fail
