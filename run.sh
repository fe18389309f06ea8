#!/usr/bin/env bash
# ./run.sh          installs what is missing, builds, and meshes the Colin27 brain into out/.
# ./run.sh ARGS...  the same set-up, then runs `octomesh ARGS...` (e.g. ./run.sh surface --help).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
source "$here/scripts/setup.sh"
octomesh_build -DOCTOMESH_BUILD_TESTS=OFF -DOCTOMESH_BUILD_BENCH=OFF >&2
bin="$OCTOMESH_BUILD/apps/octomesh"
if [ $# -gt 0 ]; then
  exec "$bin" "$@"
fi
exec "$here/scripts/default_job.sh" "$bin"
