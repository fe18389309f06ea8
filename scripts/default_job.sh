#!/usr/bin/env bash
# The main job: the Colin27 brain (ch2bet, isovalue 60) into out/.
set -euo pipefail
bin=$1
here=$(cd "$(dirname "$0")/.." && pwd)
out="$here/out"
mkdir -p "$out"
input=/usr/share/mricron/templates/ch2bet.nii.gz
"$bin" info "$input"
"$bin" surface "$input" --iso 60 -o "$out/brain_surface.vtp" --report "$out/report.json"
"$bin" render "$out/brain_surface.vtp" -o "$out/brain_surface.png"
echo "octomesh: wrote $out/brain_surface.vtp, $out/report.json and $out/brain_surface.png"
