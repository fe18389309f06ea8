#!/usr/bin/env bash
# The main job of ./run.sh: the Colin27 brain (ch2bet.nii.gz from mricron-data, isovalue 60) into
# out/: the surface, the tet mesh, their JSON reports and a picture of the surface.
set -euo pipefail
bin=$1
here=$(cd "$(dirname "$0")/.." && pwd)
out="$here/out"
mkdir -p "$out"
input=/usr/share/mricron/templates/ch2bet.nii.gz
"$bin" info "$input"
"$bin" surface "$input" --iso 60 -o "$out/brain_surface.vtp" --report "$out/brain_surface.json"
"$bin" tet "$input" --iso 60 -o "$out/brain_tets.vtu" --report "$out/brain_tets.json"
"$bin" render "$out/brain_surface.vtp" -o "$out/brain_surface.png"
echo "octomesh: wrote into $out: brain_surface.vtp, brain_surface.json, brain_tets.vtu," \
  "brain_tets.json, brain_surface.png"
