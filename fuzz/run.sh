#!/bin/sh
# Run every libFuzzer target of build-fuzz for SECONDS each, all at once.
#   sh fuzz/run.sh BUILD_DIR SECONDS
# New inputs go to BUILD_DIR/corpus/TARGET (the seeds in fuzz/corpus/TARGET
# are read, never written); a crash leaves BUILD_DIR/artifacts/TARGET-crash-*
# and fails the run: copy it into fuzz/corpus/TARGET/ as a regression input
# (ctest replays that folder: tests/CMakeLists.txt, fuzz_*_corpus).
set -u
build=$1
seconds=$2
src=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$build/artifacts"
pids=""
for t in fuzz_api fuzz_scene; do
    mkdir -p "$build/corpus/$t"
    case $t in
        fuzz_scene) extra="-dict=$src/scene.dict -max_len=4096" ;;
        *) extra="-max_len=1024" ;;
    esac
    # -timeout: one input may take at most 10 s; -rss_limit_mb: 2 GiB.
    "$build/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        $extra -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "$src/corpus/$t" \
        >"$build/$t.log" 2>&1 &
    pids="$pids $!:$t"
done
status=0
for pt in $pids; do
    pid=${pt%%:*}
    t=${pt#*:}
    if wait "$pid"; then
        echo "$t: $(grep -aE '^stat::number_of_executed_units|^stat::average_exec_per_sec|^stat::new_units_added' "$build/$t.log" | tr '\n' ' ')"
    else
        echo "$t: FAILED, see $build/$t.log and $build/artifacts/" >&2
        tail -40 "$build/$t.log" >&2
        status=1
    fi
done
exit $status
