#!/usr/bin/env bash
# Installs every build and test dependency of Kiln from Debian 12 packages.
# Idempotent: packages already present are skipped by apt-get. Run as root.
# Optional groups: --mpi (or KILN_DEPS_MPI=1) adds Open MPI for kiln-render-mpi (docs/multi-gpu.md);
# the plain build does not need it.
set -euo pipefail

packages=(
    build-essential cmake ninja-build pkg-config git
    libglm-dev nlohmann-json3-dev libtinygltf-dev libtinyobjloader-dev
    libopenimageio-dev openimageio-tools
    libzstd-dev libxxhash-dev zlib1g-dev
    libstb-dev libtinyexr-dev libcli11-dev libfmt-dev
    libgtest-dev libgmock-dev
    libembree-dev # bench/bvh only (Kiln vs Embree), optional
    clang libclang-rt-14-dev # the libFuzzer build (docs/fuzzing.md, scripts/fuzz-smoke.sh)
)

if [ "${1:-}" = "--mpi" ] || [ "${KILN_DEPS_MPI:-0}" = 1 ]; then
    packages+=(libopenmpi-dev openmpi-bin) # optional: kiln-render-mpi and tests/cli/mpi_render.sh
fi

missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
    echo "install-deps: all ${#packages[@]} packages already installed"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
