#!/bin/bash
# rebuild peer.tar.gz from work/ (patched sources, PATCH.md) + stage/ (build.sh's binaries, dlcheck,
# optionally clinfo) in ${PEER_DIR:-/tmp/tinybvh-peer}; the docs and scripts come from this folder.
set -e
HERE=$(cd "$(dirname "$0")" && pwd)
cd "${PEER_DIR:-/tmp/tinybvh-peer}"
rm -rf pkg && mkdir -p pkg/peer/source
cp stage/tiny_bvh_speedtest.v3 stage/tiny_bvh_speedtest.base stage/dlcheck pkg/peer/
cp /usr/lib/x86_64-linux-gnu/libOpenCL.so.1 pkg/peer/libOpenCL.so.1
[ -x stage/clinfo ] && cp stage/clinfo pkg/peer/ || echo "mkpkg: no stage/clinfo (run_peer.sh then reports it missing)"
cp work/dlcheck.c pkg/peer/source/
mkdir -p pkg/peer/kernels_orig
cp work/traverse.cl work/traverse_bvh2.cl work/traverse_bvh4.cl work/traverse_cwbvh.cl pkg/peer/kernels_orig/
cp work/traverse_flat.cl pkg/peer/traverse.cl   # includes expanded textually (PATCH.md P7)
cp work/traverse_novload.cl pkg/peer/traverse_novload.cl   # fallback (PATCH.md P8)
cp work/LICENSE pkg/peer/LICENSE.tinybvh
cp /usr/share/doc/ocl-icd-libopencl1/copyright pkg/peer/LICENSE.ocl-icd
cp /usr/share/doc/clinfo/copyright pkg/peer/LICENSE.clinfo 2>/dev/null || true
cp "$HERE"/README.md "$HERE"/PATCH.md "$HERE"/run_peer.sh "$HERE"/build.sh pkg/peer/
[ -f peer.patch ] && cp peer.patch pkg/peer/
cp work/tiny_bvh_speedtest.cpp work/tiny_bvh.h work/tiny_ocl.h pkg/peer/source/
cp -r work/clinc pkg/peer/source/clinc
(cd pkg && tar --owner=0 --group=0 -czf ../peer.tar.gz peer)
ls -la peer.tar.gz; sha256sum peer.tar.gz
