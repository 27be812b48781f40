#!/bin/bash
# Build command used for the carried binaries (run in peer/source, needs libOpenCL.so.1 to link against).
# Debian 12: apt-get install g++ ocl-icd-opencl-dev   (headers: the repo's own external/OpenCL/inc, copied to clinc/)
set -e
cd "$(dirname "$0")/source"
LIBDIR=${LIBDIR:-/usr/lib/x86_64-linux-gnu}
for v in v3 base; do
  if [ $v = v3 ]; then M=-march=x86-64-v3; else M=-march=x86-64; fi
  g++ -O3 $M -std=c++17 -DPEER_GPU_ONLY -DPEER_LINUX_OPENCL -Iclinc tiny_bvh_speedtest.cpp \
      -o ../tiny_bvh_speedtest.$v -static-libstdc++ -static-libgcc -pthread \
      -L$LIBDIR -l:libOpenCL.so.1 -Wl,--disable-new-dtags,-rpath,'$ORIGIN'
done
