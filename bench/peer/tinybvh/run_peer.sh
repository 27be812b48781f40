#!/usr/bin/env bash
# run_peer.sh - run tinybvh's own OpenCL GPU speed test (tiny_bvh_speedtest, patched: see PATCH.md)
# on a triangle soup:  uint32 triCount, then triCount*3 vertices as float4 (x,y,z,w) little-endian.
#
# usage:  bash run_peer.sh /path/to/soup.bin
# env (all optional):
#   TINYBVH_EYE="x,y,z" TINYBVH_TARGET="x,y,z"  explicit camera (world up = +Y); otherwise TINYBVH_CAMERA=fit
#   TINYBVH_CAMERA=fit|builtin                   fit = bounding-box camera (default), builtin = Sponza camera
#   PEER_TIMEOUT=90                              seconds for the speedtest itself (diagnostics add < ~30 s)
#   PEER_TARBALL=/path/peer.tar.gz               default: peer.tar.gz next to this script
#   PEER_WORKROOT=/tmp                           where the work dir (unpacked package, vendors/, log) is created
#   PEER_BIN=v3|base                             force binary (default: v3 if the CPU has AVX2/FMA/BMI2/F16C/MOVBE)
# exit: 0 = all three GPU kernels reported, 1 = failure, 2 = ran but not on an NVIDIA OpenCL device.
set -u
SOUP="${1:-}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
TARBALL="${PEER_TARBALL:-$HERE/peer.tar.gz}"
TMO="${PEER_TIMEOUT:-90}"
say() { echo "[peer] $*"; }
die() { echo "[peer] FATAL: $*"; exit 1; }
tmo() { local s=$1; shift; if command -v timeout >/dev/null; then timeout -k 2 "$s" "$@"; else "$@"; fi; }

[ -n "$SOUP" ] || die "usage: bash run_peer.sh /path/to/soup.bin"
[ -f "$SOUP" ] || die "soup file not found: $SOUP"
SOUP="$(readlink -f "$SOUP")"
if [ ! -f "$TARBALL" ] && [ -x "$HERE/tiny_bvh_speedtest.v3" ]; then TARBALL=""   # running from an unpacked peer/ dir
else [ -f "$TARBALL" ] || die "package not found: $TARBALL (set PEER_TARBALL)"; fi

# ---- soup sanity: size must be 4 + 48*count ----
SIZE=$(stat -c %s "$SOUP")
[ "$SIZE" -ge 4 ] || die "soup too small ($SIZE bytes)"
COUNT=$(od -An -t u4 -N 4 --endian=little "$SOUP" 2>/dev/null | tr -d ' ')
[ -n "$COUNT" ] || COUNT=$(od -An -t u4 -N 4 "$SOUP" | tr -d ' ')
EXPECT=$((4 + 48 * COUNT))
say "soup: $SOUP  size=$SIZE bytes  header triCount=$COUNT  expected size=$EXPECT"
[ "$COUNT" -gt 0 ] || die "triangle count is 0"
[ "$COUNT" -le 44739242 ] || die "triCount $COUNT too large: the speedtest computes count*3*16 in a signed int"
[ "$SIZE" -ge "$EXPECT" ] || die "soup is truncated (need $EXPECT bytes for $COUNT triangles)"
[ "$SIZE" -eq "$EXPECT" ] || say "WARNING: soup has $((SIZE - EXPECT)) trailing bytes (ignored by the speedtest)"

# ---- unpack ----
WORK="$(mktemp -d "${PEER_WORKROOT:-/tmp}/tinybvh-peer-run.XXXXXX")" || die "mktemp failed"
if [ -n "$TARBALL" ]; then tar -xzf "$TARBALL" -C "$WORK" || die "cannot unpack $TARBALL"
else cp -r "$HERE" "$WORK/peer" || die "cannot copy $HERE"; fi
PKG="$WORK/peer"
[ -d "$PKG" ] || die "bad package layout (no peer/ in tarball)"
mkdir -p "$PKG/testdata"
# the speedtest hard-codes ./testdata/cryteksponza.bin (relative to its cwd)
ln -sf "$SOUP" "$PKG/testdata/cryteksponza.bin"
say "workdir: $PKG ; testdata/cryteksponza.bin -> $SOUP"

# ---- diagnostics ----
say "---- system ----"
uname -a
(ldd --version 2>&1 | head -1) || true
grep -m1 "model name" /proc/cpuinfo || true
echo "cores: $(nproc 2>/dev/null)"
if command -v nvidia-smi >/dev/null; then
  tmo 8 nvidia-smi --query-gpu=index,name,driver_version,memory.total --format=csv,noheader 2>&1 || say "nvidia-smi failed"
else say "nvidia-smi: not found"; fi
echo "CUDA_VISIBLE_DEVICES=${CUDA_VISIBLE_DEVICES-<unset>}  NVIDIA_DRIVER_CAPABILITIES=${NVIDIA_DRIVER_CAPABILITIES-<unset>}"
say "---- OpenCL / NVIDIA libraries ----"
echo "ldconfig -p (OpenCL / nvidia-opencl / cuda):"
LDC="$( (ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null) | grep -E 'libOpenCL\.so|libnvidia-opencl\.so|libcuda\.so' )"
echo "${LDC:-  (none)}"
FOUND="$(tmo 8 find /usr/lib /usr/lib64 /usr/lib32 /usr/local/nvidia /usr/local/cuda* /lib /lib64 /opt \
         -maxdepth 4 -name 'libnvidia-opencl.so*' 2>/dev/null | sort -u)"
echo "find libnvidia-opencl.so*:"; echo "${FOUND:-  (none)}"
NVOCL=""
if echo "$LDC" | grep -q 'libnvidia-opencl\.so\.1 '; then NVOCL="libnvidia-opencl.so.1"
else
  NVOCL="$(echo "$FOUND" | grep -m1 'libnvidia-opencl\.so\.1$' || true)"
  [ -n "$NVOCL" ] || NVOCL="$(echo "$FOUND" | grep -m1 . || true)"
fi
[ -n "$NVOCL" ] || say "WARNING: libnvidia-opencl.so.1 not found anywhere: the NVIDIA OpenCL ICD is missing" \
                       "(container without NVIDIA_DRIVER_CAPABILITIES=compute?). The run will most likely fail."
echo "/etc/OpenCL/vendors:"; ls -la /etc/OpenCL/vendors 2>/dev/null || echo "  (missing)"
for f in /etc/OpenCL/vendors/*.icd; do [ -f "$f" ] && echo "  $f: $(cat "$f")"; done 2>/dev/null

# ---- ICD setup ----
if [ -f /etc/OpenCL/vendors/nvidia.icd ]; then
  say "using system ICD dir /etc/OpenCL/vendors (has nvidia.icd)"
  unset OCL_ICD_VENDORS
else
  mkdir -p "$WORK/vendors"
  for f in /etc/OpenCL/vendors/*.icd; do [ -f "$f" ] && cp "$f" "$WORK/vendors/"; done 2>/dev/null
  echo "${NVOCL:-libnvidia-opencl.so.1}" > "$WORK/vendors/nvidia.icd"
  export OCL_ICD_VENDORS="$WORK/vendors"
  say "no /etc/OpenCL/vendors/nvidia.icd: OCL_ICD_VENDORS=$OCL_ICD_VENDORS"
  for f in "$WORK"/vendors/*.icd; do echo "  $f: $(cat "$f")"; done
fi
# if the NVIDIA lib is only found by path (not in the ld cache), let its siblings (libcuda etc.) resolve
case "$NVOCL" in /*) export LD_LIBRARY_PATH="$(dirname "$NVOCL")${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
                     say "LD_LIBRARY_PATH=$LD_LIBRARY_PATH";; esac

say "---- dlopen check of the NVIDIA ICD ----"
"$PKG/dlcheck" "${NVOCL:-libnvidia-opencl.so.1}" 2>&1 || true

# ---- binary choice ----
FLAGS="$(grep -m1 '^flags' /proc/cpuinfo 2>/dev/null)"
BIN="${PEER_BIN:-}"
if [ -z "$BIN" ]; then
  BIN=v3; for f in avx2 fma bmi2 f16c movbe; do echo "$FLAGS" | grep -qw "$f" || BIN=base; done
fi
EXE="$PKG/tiny_bvh_speedtest.$BIN"
[ -x "$EXE" ] || die "missing $EXE"
say "binary: $(basename "$EXE")"
say "---- ldd ----"; ldd "$EXE" 2>&1
say "---- clinfo -l (carried clinfo, carried loader) ----"
CLI="$(LD_LIBRARY_PATH="$PKG${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" tmo 10 "$PKG/clinfo" -l 2>&1)"; echo "rc=$? ${CLI:-(no OpenCL platforms/devices visible)}"

# ---- camera ----
if [ -n "${TINYBVH_EYE:-}" ] && [ -n "${TINYBVH_TARGET:-}" ]; then say "camera: eye=$TINYBVH_EYE target=$TINYBVH_TARGET"
else export TINYBVH_CAMERA="${TINYBVH_CAMERA:-fit}"; say "camera: TINYBVH_CAMERA=$TINYBVH_CAMERA"; fi

# ---- run ----
say "---- tiny_bvh_speedtest (timeout ${TMO}s) ----"
cd "$PKG" || die "cd failed"
FALLBACK=0
runit() {
  T0=$(date +%s.%N)
  tmo "$1" "$EXE" 2>&1 | tee "$WORK/speedtest.log"
  RC=${PIPESTATUS[0]}
  T1=$(date +%s.%N)
  echo
  say "speedtest exit code $RC (note: tiny_ocl's FatalError exits 0; 124 = timeout), wall $(awk "BEGIN{printf \"%.1f\", $T1-$T0}") s"
}
SECONDS=0
runit "$TMO"
if [ -s "$PKG/errorlog.txt" ]; then
  say "OpenCL kernel build FAILED; build log (errorlog.txt):"; head -c 4000 "$PKG/errorlog.txt" | tr -d "\000"; echo
  # [P8] fallback: the same upstream kernels with USE_VLOAD_VSTORE off (its generic path), only if the original build fails
  if [ -f "$PKG/traverse_novload.cl" ] && [ "$SECONDS" -lt 30 ]; then
    say "RETRY with fallback kernel config (traverse_novload.cl: USE_VLOAD_VSTORE disabled) - results will be marked"
    mv "$PKG/errorlog.txt" "$PKG/errorlog.first.txt"; cp "$PKG/traverse_novload.cl" "$PKG/traverse.cl"; FALLBACK=1
    runit $((TMO - SECONDS > 5 ? TMO - SECONDS : 5))
    [ -s "$PKG/errorlog.txt" ] && { say "fallback build also FAILED:"; head -c 4000 "$PKG/errorlog.txt" | tr -d "\000"; echo; }
  fi
fi

# ---- summary ----
say "================ SUMMARY ================"
LOG="$WORK/speedtest.log"
grep -E '^(Device #|hardware detected|camera|primary rays|Loading triangle)' "$LOG" | sed 's/^/[peer] /'
N=0
for k in "BVH_GPU:Aila-Laine BVH2 (BVH_GPU)" "BVH4_GPU:BVH4_GPU" "BVH8_CWBVH:CWBVH (BVH8_CWBVH)"; do
  key="${k%%:*}"; name="${k#*:}"
  v="$(grep -E "^- ${key} +- primary:" "$LOG" | grep -oE '[0-9.]+MRays/s' | head -1)"
  if [ -n "$v" ]; then N=$((N+1)); say "RESULT ${name}: ${v%MRays/s} MRays/s (2,457,600 primary rays, kernel time, mean of 8 runs)"
  else say "RESULT ${name}: missing"; fi
done
grep -E '^!! Validation' "$LOG" | sed 's/^/[peer] /'
[ "$FALLBACK" = 1 ] && say "NOTE: results use the FALLBACK kernel config (USE_VLOAD_VSTORE off), not upstream's default for this vendor"
if [ "$N" -ne 3 ]; then say "FAILED: $N of 3 GPU results (see output above)"; exit 1; fi
grep -q '^hardware detected: NVIDIA' "$LOG" || { say "WARNING: OpenCL device is not NVIDIA - these are not GPU numbers"; exit 2; }
say "OK"
exit 0
