#!/usr/bin/env bash
# ./test.sh  installs what is missing, builds everything, and runs the whole test suite (ctest).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/scripts/setup.sh"
octomesh_build -DOCTOMESH_BUILD_TESTS=ON
cd "$OCTOMESH_BUILD"
ctest --output-on-failure --timeout 900 -j "$(nproc 2>/dev/null || echo 2)" "$@"
