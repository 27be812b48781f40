#!/usr/bin/env bash
# One device call, about 7 minutes: bench/gpu_session_trace.sh on what one 64 MiB carry holds.
# The pack (.carry/trace.tgz, made by bench/pack_trace.sh) unpacks to .carry/trace/: bin/ (this
# commit's kiln-render, kiln-trace-bench, test_cuda_agreement), base/kiln-render (the previous
# commit's), scenes/ (the textured and env-lit files only the full compiler makes), peer/ (tinybvh's
# speed test, docs/bench.md "A public peer"), kiln/ (scripts/bundle.sh: kiln-compile-lite, kiln-dump
# and the assets). Every bench scene is compiled on the box: their .kiln files (spheres1m 144 MiB)
# are far larger than the JSONs and meshes they come from.
#
#   tar xzf .carry/trace.tgz && bash bench/gpu_session_trace_lean.sh
#
# Writes to $OUT only trace_results.tgz (every log, table and JSON), steps.txt, machine.txt and
# trace_summary.md (the trace tables and the peer's results), at most 8 files. BENCH_SCENES,
# PEER_SCENES, RENDERS and DEADLINE pass through (defaults below).
set -uo pipefail
FINAL=${OUT:-out/gpu}
mkdir -p "$FINAL"
T=.carry/trace
[ -d $T/bin ] || tar xzf .carry/trace.tgz || { echo "cannot unpack .carry/trace.tgz"; exit 1; }
WORK=/tmp/trace-results
rm -rf $WORK && mkdir -p $WORK
t0=$SECONDS
CARRY=$T DIST=$T/kiln OUT=$WORK \
    BENCH_SCENES=${BENCH_SCENES:-bunny_cornell,spheres1m,dragons7m,dragons_box7m} \
    PEER_SCENES=${PEER_SCENES:-spheres1m,bunny_cornell} \
    RENDERS=${RENDERS:-megakernel,noregen} DEADLINE=${DEADLINE:-400} \
    bash bench/gpu_session_trace.sh > $WORK/session.txt 2>&1
rc=$?
echo "== gpu_session_trace.sh exit $rc in $((SECONDS - t0)) s" >> $WORK/steps.txt
{
    echo "# Trace-only bench and peer ($(cat $T/COMMIT 2>/dev/null))"
    echo
    sed 's/^/    /' $WORK/machine.txt 2>/dev/null
    for f in $WORK/trace_bench_*.md; do [ -f "$f" ] && { echo; cat "$f"; }; done
    echo
    echo "## tinybvh peer"
    for f in $WORK/peer_tinybvh_*.txt; do
        [ -f "$f" ] || continue
        echo; echo "### ${f##*/peer_tinybvh_}"; echo '```'
        grep -E "RESULT|^\[peer\] (camera|Device|hardware|primary|Loading)|Validation|FALLBACK|FAILED|FATAL|WARNING" "$f"
        echo '```'
    done
    echo; echo "## steps"; echo '```'; cat $WORK/steps.txt; echo '```'
} > $WORK/trace_summary.md
tar czf "$FINAL/trace_results.tgz" -C $WORK . 2>/dev/null
cp $WORK/steps.txt $WORK/machine.txt $WORK/trace_summary.md "$FINAL/" 2>/dev/null
cat $WORK/trace_summary.md
exit $rc
