#!/usr/bin/env bash
# Side-by-side timing of two tonemeter binaries, the method behind the README's "what each
# change bought" figures: both render the same scene at the same time, one per core, one
# thread each (so they share the machine's noise), and they swap cores every round. Prints
# each round's ratio of render-pass throughput (new / base, from the reports' rays/s) and
# the median. A ratio above 1 means NEW is faster.
#
#   scripts/ab.sh BASE_BINARY NEW_BINARY SCENE [ROUNDS=6] [extra render options...]
#   e.g. cp target/release/tonemeter /tmp/tm_base; (change, cargo build --release);
#        scripts/ab.sh /tmp/tm_base target/release/tonemeter scenes/default.gltf
set -euo pipefail
if (($# < 3)); then
  sed -n 2,10p "$0" >&2
  exit 2
fi
base=$1 new=$2 scene=$3 rounds=${4:-6}
shift $(($# < 4 ? 3 : 4))
command -v taskset >/dev/null || { echo "ab.sh: needs taskset (util-linux)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
rate() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["rays"]["per_s"])' "$1"/*.json; }
ratios=()
for r in $(seq 1 "$rounds"); do
  if ((r % 2)); then cb=0 cn=1; else cb=1 cn=0; fi
  rm -rf "$work/base" "$work/new"
  taskset -c $cb "$base" render "$scene" --threads 1 --resolution 320x240 --spp 8 \
    --out "$work/base" "$@" >/dev/null 2>"$work/base.err" &
  pb=$!
  taskset -c $cn "$new" render "$scene" --threads 1 --resolution 320x240 --spp 8 \
    --out "$work/new" "$@" >/dev/null 2>"$work/new.err" &
  pn=$!
  wait $pb || { cat "$work/base.err" >&2; exit 1; }
  wait $pn || { cat "$work/new.err" >&2; exit 1; }
  b=$(rate "$work/base") n=$(rate "$work/new")
  ratio=$(python3 -c "print(f'{$n / $b:.4f}')")
  ratios+=("$ratio")
  python3 -c "print(f'round $r: new/base {$ratio}  (base {$b / 1e6:.3f}, new {$n / 1e6:.3f} Mrays/s)')"
done
python3 -c "import statistics,sys; print(f'median new/base over $rounds rounds: {statistics.median(map(float, sys.argv[1:])):.4f}')" "${ratios[@]}"
