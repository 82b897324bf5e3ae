#!/usr/bin/env bash
# Regenerate the contact sheets in docs/sheets/: every scene in scenes/ rendered small and
# mapped with every operator (the survey's colour plates, one sheet per scene).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$root/target/release/tonemeter"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$root/docs/sheets"
for scene in "$root"/scenes/*.gltf; do
  stem="$(basename "$scene" .gltf)"
  "$bin" render "$scene" --resolution 160x120 --spp "${SPP:-64}" --seed 1 --tonemap all --out "$tmp" >/dev/null
  cp "$tmp/$stem.sheet.png" "$root/docs/sheets/$stem.sheet.png"
  echo "docs/sheets/$stem.sheet.png"
done
