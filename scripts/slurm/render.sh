#!/usr/bin/env bash
# Render one scene on a Slurm cluster as N shards and merge them:
#
#   scripts/slurm/render.sh SCENE --shards N [--out DIR] [--cpus-per-task C] [--partition P]
#                           [--time T] [--tonemeter PATH] [render options...]
#
# submits a job array of N shard jobs (`tonemeter render SCENE --shard auto`) and a merge job
# that runs only after every shard succeeded (--dependency=afterok), which writes into DIR
# what a single `tonemeter render SCENE --out DIR` writes. DIR must be on a file system all
# nodes share; the shards go to DIR/shards, one log per task to DIR/logs, the job scripts to
# DIR/slurm. The jobs run in the current folder, which must be shared too (a relative SCENE
# stays relative). Render options (--spp, --resolution, --seed, ...) are passed to every shard.
#
#   --only-shard I[,J...]  resubmit only these shards (after a failure) and a new merge after them
#   --merge-only           submit only the merge (the shards' files are already in DIR/shards)
#
# Defaults: --out ./out, --cpus-per-task $TONEMETER_CPUS_PER_TASK or 2, --tonemeter
# $TONEMETER or the `tonemeter` on PATH. sbatch's own SBATCH_* variables (SBATCH_ACCOUNT,
# SBATCH_PARTITION, SBATCH_TIMELIMIT, ...) apply as usual. Usage errors exit 2.
set -euo pipefail

usage() {
  sed -n '2,/^set /p' "$0" | sed -n 's/^# \{0,1\}//p' >&2
  exit 2
}
bad() { echo "render.sh: $*" >&2; exit 2; }
need_value() { [ $# -ge 2 ] && [ -n "$2" ] || bad "$1 needs a value"; }

scene="" shards="" out=out cpus=${TONEMETER_CPUS_PER_TASK:-2} partition="" time_limit=""
tonemeter=${TONEMETER:-} only="" merge_only=0
render_opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h | --help) usage ;;
    --shards) need_value "$@"; shards=$2; shift 2 ;;
    --shards=*) shards=${1#*=}; shift ;;
    --out) need_value "$@"; out=$2; shift 2 ;;
    --out=*) out=${1#*=}; shift ;;
    --cpus-per-task) need_value "$@"; cpus=$2; shift 2 ;;
    --cpus-per-task=*) cpus=${1#*=}; shift ;;
    --partition) need_value "$@"; partition=$2; shift 2 ;;
    --partition=*) partition=${1#*=}; shift ;;
    --time) need_value "$@"; time_limit=$2; shift 2 ;;
    --time=*) time_limit=${1#*=}; shift ;;
    --tonemeter) need_value "$@"; tonemeter=$2; shift 2 ;;
    --tonemeter=*) tonemeter=${1#*=}; shift ;;
    --only-shard) need_value "$@"; only=$2; shift 2 ;;
    --only-shard=*) only=${1#*=}; shift ;;
    --merge-only) merge_only=1; shift ;;
    --shard | --shard=* | --samples | --samples=* | --threads | --threads=*)
      bad "$1 is set by this script (one shard per array task, --threads from --cpus-per-task)" ;;
    -*) render_opts+=("$1"); shift ;;
    *)
      if [ -z "$scene" ]; then scene=$1; else render_opts+=("$1"); fi
      shift ;;
  esac
done

[ -n "$scene" ] || bad "no scene given (usage: render.sh SCENE --shards N [options])"
[ -n "$shards" ] || bad "--shards N is required"
[[ $shards =~ ^[1-9][0-9]*$ ]] || bad "--shards must be a whole number ≥ 1, not '$shards'"
[[ $cpus =~ ^[1-9][0-9]*$ ]] || bad "--cpus-per-task must be a whole number ≥ 1, not '$cpus'"
[ -f "$scene" ] || { echo "render.sh: $scene: no such scene file (the scene comes first: render.sh SCENE --shards N ...)" >&2; exit 1; }
if [ -n "$only" ]; then
  [ "$merge_only" = 0 ] || bad "--only-shard and --merge-only exclude each other"
  [[ $only =~ ^[0-9]+(,[0-9]+)*$ ]] || bad "--only-shard takes shard numbers like 2 or 1,3, not '$only'"
  for i in ${only//,/ }; do
    [ "$i" -lt "$shards" ] || bad "--only-shard $i: shards are numbered 0 to $((shards - 1))"
  done
fi
command -v sbatch >/dev/null || { echo "render.sh: sbatch not found (is this a Slurm login node?)" >&2; exit 1; }

given_tonemeter=$tonemeter
if [ -z "$tonemeter" ]; then
  tonemeter=$(command -v tonemeter) \
    || { echo "render.sh: no tonemeter on PATH; pass --tonemeter PATH or set TONEMETER" >&2; exit 1; }
fi
[ -x "$tonemeter" ] || { echo "render.sh: $tonemeter is not an executable" >&2; exit 1; }

abs() { (cd "$(dirname "$1")" && printf '%s/%s\n' "$(pwd)" "$(basename "$1")"); }
tonemeter=$(abs "$tonemeter")
mkdir -p "$out/shards" "$out/logs" "$out/slurm"
out=$(cd "$out" && pwd)
stem=$(basename "$scene")
stem=${stem%.*}

# A job script with its arguments quoted once here, so nothing is re-split on the node.
quoted() { printf ' %q' "$@"; }
shard_script=$out/slurm/$stem.shard.sh
merge_script=$out/slurm/$stem.merge.sh
parts=()
for ((i = 0; i < shards; i++)); do parts+=("$out/shards/$stem.shard-$i-of-$shards.exr"); done
cat >"$shard_script" <<EOF
#!/usr/bin/env bash
# One shard of $stem (written by scripts/slurm/render.sh). The full array runs --shard auto;
# a resubmitted subset (--only-shard) names its shard, since auto counts from the array's start.
set -euo pipefail
if [ -n "\${TONEMETER_SHARD_NAMED:-}" ]; then shard=\$SLURM_ARRAY_TASK_ID/$shards; else shard=auto; fi
exec$(quoted "$tonemeter" render "$scene") --shard "\$shard" --threads "\${SLURM_CPUS_PER_TASK:-$cpus}"$(quoted --out "$out/shards" ${render_opts[@]+"${render_opts[@]}"})
EOF
cat >"$merge_script" <<EOF
#!/usr/bin/env bash
# The merge of $stem's $shards shards (written by scripts/slurm/render.sh).
set -euo pipefail
exec$(quoted "$tonemeter" merge "${parts[@]}") --threads "\${SLURM_CPUS_PER_TASK:-$cpus}"$(quoted --out "$out")
EOF
chmod +x "$shard_script" "$merge_script"

# The jobs run where this was started (the scene path stays as given, so the outputs'
# metadata equal those of `tonemeter render` run here).
common=(--parsable --chdir "$(pwd)" --cpus-per-task "$cpus")
[ -n "$partition" ] && common+=(--partition "$partition")
[ -n "$time_limit" ] && common+=(--time "$time_limit")
jobid() { local id; id=$("$@") || exit 1; echo "${id%%;*}"; }

# How this submission was asked for, minus the resubmit switches: the base of the hints.
again=$(quoted "$0" "$scene" --shards "$shards" --out "$out" --cpus-per-task "$cpus")
[ -n "$partition" ] && again+=$(quoted --partition "$partition")
[ -n "$time_limit" ] && again+=$(quoted --time "$time_limit")
[ -n "$given_tonemeter" ] && again+=$(quoted --tonemeter "$tonemeter")
[ ${#render_opts[@]} -gt 0 ] && again+=$(quoted "${render_opts[@]}")

dep=() shard_job=""
if [ "$merge_only" = 0 ]; then
  if [ -n "$only" ]; then
    array=$only
    named=(--export "ALL,TONEMETER_SHARD_NAMED=1")
  else
    array=0-$((shards - 1))
    named=()
  fi
  shard_job=$(jobid sbatch "${common[@]}" --job-name "tonemeter-shard-$stem" --array "$array" \
    --output "$out/logs/$stem.shard-%a.job-%A.log" ${named[@]+"${named[@]}"} "$shard_script")
  if [ -n "$only" ]; then n_sub=$(tr ',' '\n' <<<"$only" | wc -l); else n_sub=$shards; fi
  echo "shards: job $shard_job, array $array ($n_sub of $shards shards, $cpus CPUs each), into $out/shards"
  dep=(--dependency "afterok:$shard_job")
fi
merge_job=$(jobid sbatch "${common[@]}" --job-name "tonemeter-merge-$stem" ${dep[@]+"${dep[@]}"} \
  --output "$out/logs/$stem.merge.job-%j.log" "$merge_script")
if [ "$merge_only" = 0 ]; then
  echo "merge:  job $merge_job, after every shard of job $shard_job succeeded, into $out"
else
  echo "merge:  job $merge_job, into $out"
fi
echo "logs:   $out/logs"
echo "watch:  squeue -t all -j ${shard_job:+$shard_job,}$merge_job -o '%.10i %.24j %.10T %.8M %R'"
if [ "$merge_only" = 0 ]; then
  echo "if a shard fails, the merge never starts (squeue: DependencyNeverSatisfied): scancel $merge_job, then"
  echo "  resubmit shard I alone, with a new merge: $again --only-shard I"
  echo "  or re-run only the merge:                 $again --merge-only"
fi
