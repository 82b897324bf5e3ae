#!/bin/sh
# Fill fuzz/corpus/<target>/ (gitignored) from the scenes in scenes/ and ../shared/scenes/
# and the malformed corpus in tests/malformed/, read at run time, never committed.
# EXR seeds are rendered files found under out/ or the test outputs, if any, plus
# tests/malformed/*.exr.
set -eu
cd "$(dirname "$0")/.."
C=fuzz/corpus
mkdir -p $C/gltf $C/obj $C/sidecar $C/exr $C/diffusor_json
for f in scenes/*.gltf ../shared/scenes/*/*.glb tests/malformed/*.gltf tests/malformed/*.glb; do
  [ -f "$f" ] && cp "$f" "$C/gltf/$(echo "$f" | tr / _)"
done
# OBJ seeds: OBJ text, a line '#MTL', then the MTL text; mtllib points at scene.mtl.
for f in ../shared/scenes/*/*.obj tests/malformed/*.obj; do
  [ -f "$f" ] || continue
  mtl=$(sed -n 's/^mtllib[[:space:]]*//p' "$f" | head -n1)
  out="$C/obj/$(echo "$f" | tr / _)"
  sed 's/^mtllib.*/mtllib scene.mtl/' "$f" > "$out"
  if [ -n "$mtl" ] && [ -f "$(dirname "$f")/$mtl" ]; then
    printf '\n#MTL\n' >> "$out"; cat "$(dirname "$f")/$mtl" >> "$out"
  fi
done
# Sidecar seeds: every geometry names the target's one-triangle geom.obj.
for f in scenes/*.toml tests/malformed/*.toml; do
  [ -f "$f" ] || continue
  case "$f" in *regress.toml) continue ;; esac
  sed 's/^geometry[[:space:]]*=.*/geometry = "geom.obj"/' "$f" > "$C/sidecar/$(echo "$f" | tr / _)"
done
for f in $(find scenes tests/malformed out -name '*.exr' 2>/dev/null | head -n 50); do
  [ "$(wc -c < "$f")" -le 200000 ] && cp "$f" "$C/exr/$(echo "$f" | tr / _)"
done
for f in tests/malformed/*.json $(find out -name '*.json' 2>/dev/null | head -n 10); do
  [ -f "$f" ] && cp "$f" "$C/diffusor_json/$(echo "$f" | tr / _)"
done
printf '[1.5, 300, {"illuminance_lux": 2}]' > $C/diffusor_json/array
printf '{"diffusors": [{"name": "a", "illuminance_lux": 500.0}]}' > $C/diffusor_json/report
for t in gltf obj sidecar exr diffusor_json; do echo "$t: $(ls $C/$t | wc -l) seeds"; done
