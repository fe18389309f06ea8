# Sourced by run.sh and test.sh: installs the Debian packages octomesh needs (only those missing)
# and builds octomesh into build/. Works on a fresh machine as root, or with sudo.
set -euo pipefail
OCTOMESH_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OCTOMESH_BUILD=${OCTOMESH_BUILD:-$OCTOMESH_ROOT/build}

OCTOMESH_PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  libeigen3-dev libtbb-dev libgmp-dev
  libopenvdb-dev libboost-iostreams-dev
  libinsighttoolkit5-dev libvtk9-dev
  libgtest-dev libcli11-dev nlohmann-json3-dev
  mricron-data xvfb xauth
  gmsh libcgal-dev
)

octomesh_install_packages() {
  local missing=()
  for p in "${OCTOMESH_PACKAGES[@]}"; do
    if [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" != "install ok installed" ]; then
      missing+=("$p")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "octomesh: installing missing Debian packages: ${missing[*]}" >&2
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -q
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
    "${missing[@]}"
}

octomesh_build() {
  # ccache with a base dir makes a fresh clone in another folder reuse earlier compilations.
  export CCACHE_BASEDIR="$OCTOMESH_ROOT"
  export CCACHE_NOHASHDIR=1
  local jobs
  jobs=$(nproc 2>/dev/null || echo 2)
  cmake -S "$OCTOMESH_ROOT" -B "$OCTOMESH_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
  cmake --build "$OCTOMESH_BUILD" -j "$jobs"
}

octomesh_install_packages
