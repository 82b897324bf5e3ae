#!/bin/sh
# Run the fuzz targets one after another, each for $SECS seconds (default 600), niced, one job.
# Logs go to fuzz/logs/<target>.log (gitignored). Usage: fuzz/run.sh [target...]
set -u
cd "$(dirname "$0")"
SECS=${SECS:-600}
mkdir -p logs
for t in ${@:-gltf exr obj sidecar diffusor_json}; do
  RUSTC_BOOTSTRAP=1 nice -n 19 cargo fuzz run -s none "$t" "corpus/$t" -- \
    -max_total_time="$SECS" -rss_limit_mb=2048 -timeout=10 \
    -print_final_stats=1 > "logs/$t.log" 2>&1
  echo "$t: exit $?; $(grep -E '^Done [0-9]+ runs' logs/$t.log)"
done
