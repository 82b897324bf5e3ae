#!/usr/bin/env bash
# A throw-away single-node Slurm cluster on this machine, for trying scripts/slurm/render.sh
# and for the test suite:
#
#   scripts/slurm/local-cluster.sh install        # apt-get install slurm-wlm munge if missing
#   scripts/slurm/local-cluster.sh start DIR      # munged + slurmctld + slurmd, all state in DIR
#   export SLURM_CONF=DIR/slurm.conf              # then sbatch, squeue, scontrol ... talk to it
#   scripts/slurm/local-cluster.sh stop DIR       # cancels its jobs, stops what start started
#
# Everything lives in DIR (configuration, munge key and socket, state, spool, logs); the
# daemons listen on 127.0.0.1 only, on two free ports above 20000, and run as root
# (SlurmUser=root). Process tracking by /proc (proctrack/linuxproc) and no task plugin
# (task/none) because containers often cannot create cgroups. `stop` signals only processes
# whose environment carries TONEMETER_LOCAL_SLURM=DIR, i.e. the daemons `start` launched and
# the job steps they forked, nothing else. Exit 77 from `install` = cannot install (reason
# printed), as tests/view/run.sh does for Chromium.
set -euo pipefail

die() { echo "local-cluster: $*" >&2; exit 1; }
skip() { echo "SKIP: $*"; exit 77; }

have_slurm() {
  command -v slurmctld >/dev/null && command -v slurmd >/dev/null && command -v sbatch >/dev/null \
    && command -v munged >/dev/null && command -v mungekey >/dev/null
}

install() {
  have_slurm && return 0
  echo "local-cluster: slurm-wlm or munge is missing; running: apt-get update && apt-get install -y --no-install-recommends slurm-wlm munge (a minute the first time)" >&2
  [ "$(id -u)" = 0 ] || skip "slurm-wlm/munge missing and not root, cannot apt-get install them"
  command -v apt-get >/dev/null 2>&1 || skip "slurm-wlm/munge missing and no apt-get"
  # The view test may be installing Chromium at the same time: the two installs take turns
  # (flock on a shared file), and apt waits for a lock held by anything else.
  flock /tmp/tonemeter-apt.lock sh -c 'apt-get -o DPkg::Lock::Timeout=900 update &&
    DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=900 install -y --no-install-recommends slurm-wlm munge' >&2 \
    || skip "apt-get install slurm-wlm munge failed (no network or no Debian mirror?)"
  have_slurm || skip "apt-get ran but slurmctld/slurmd/sbatch/munged are still missing"
}

port_in_use() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

free_port() {
  local p
  for _ in $(seq 1 200); do
    p=$((20000 + RANDOM % 30000))
    if ! port_in_use "$p" && [ "$p" != "${1:-}" ]; then echo "$p"; return 0; fi
  done
  die "no free port found between 20000 and 50000"
}

# The pids of processes whose environment holds exactly TONEMETER_LOCAL_SLURM=$dir.
ours() {
  local marker="TONEMETER_LOCAL_SLURM=$1" f pid
  for f in /proc/[0-9]*/environ; do
    pid=${f#/proc/}; pid=${pid%/environ}
    [ "$pid" = "$$" ] && continue
    if { tr '\0' '\n' <"$f"; } 2>/dev/null | grep -qxF "$marker"; then echo "$pid"; fi
  done
}

start() {
  local dir=$1
  [ "$(id -u)" = 0 ] || die "start needs root (the daemons run as SlurmUser=root)"
  have_slurm || die "slurm-wlm/munge not installed; run: $0 install"
  mkdir -p "$dir"
  dir=$(cd "$dir" && pwd)
  [ -e "$dir/slurm.conf" ] && die "$dir already holds a cluster (stop it first, or use a fresh folder)"
  mkdir -p "$dir"/{munge,state,spool,log}
  chmod 711 "$dir/munge" # the key is 0600; clients need x to reach the socket
  local host ctld_port d_port cpus mem_mb
  host=$(hostname -s)
  ctld_port=$(free_port)
  d_port=$(free_port "$ctld_port")
  cpus=$(nproc)
  mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 / 2)}' /proc/meminfo)

  cat >"$dir/slurm.conf" <<EOF
# Single-node test cluster written by scripts/slurm/local-cluster.sh; all paths in $dir.
ClusterName=tonemeter-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MinJobAge=600
MaxArraySize=1001
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  # Not read with proctrack/linuxproc + task/none, but slurmd looks for the file.
  cat >"$dir/cgroup.conf" <<EOF
CgroupPlugin=autodetect
IgnoreSystemd=yes
ConstrainCores=no
ConstrainRAMSpace=no
EOF

  export TONEMETER_LOCAL_SLURM=$dir SLURM_CONF=$dir/slurm.conf
  mungekey --create --keyfile "$dir/munge/munge.key" --force >/dev/null 2>&1 \
    || dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
  chmod 600 "$dir/munge/munge.key"
  munged --force --key-file "$dir/munge/munge.key" --socket "$dir/munge/munge.socket" \
    --pid-file "$dir/munge/munged.pid" --log-file "$dir/log/munged.log" \
    --seed-file "$dir/munge/munged.seed" \
    || { stop "$dir"; die "munged did not start (log: $dir/log/munged.log)"; }
  slurmctld -f "$dir/slurm.conf" \
    || { stop "$dir"; die "slurmctld did not start: $(tail -n 5 "$dir/log/slurmctld.log" 2>/dev/null)"; }
  slurmd -f "$dir/slurm.conf" -N "$host" \
    || { stop "$dir"; die "slurmd did not start: $(tail -n 5 "$dir/log/slurmd.log" 2>/dev/null)"; }

  # Up = the node is idle (slurmd registered with the controller).
  local state=""
  for _ in $(seq 1 60); do
    state=$(sinfo -h -N -n "$host" -o %T 2>/dev/null || true)
    case "$state" in idle*) break ;; esac
    sleep 0.5
  done
  case "$state" in
    idle*) ;;
    *) echo "--- slurmctld.log" >&2; tail -n 20 "$dir/log/slurmctld.log" >&2 || true
       echo "--- slurmd.log" >&2; tail -n 20 "$dir/log/slurmd.log" >&2 || true
       stop "$dir"; die "node $host did not become idle within 30 s (state: ${state:-none})" ;;
  esac
  echo "local-cluster: up in $dir (node $host, $cpus CPUs, slurmctld 127.0.0.1:$ctld_port, slurmd 127.0.0.1:$d_port)"
  echo "export SLURM_CONF=$dir/slurm.conf"
}

stop() {
  local dir=$1
  [ -d "$dir" ] || return 0
  dir=$(cd "$dir" && pwd)
  if [ -e "$dir/slurm.conf" ] && [ -S "$dir/munge/munge.socket" ]; then
    SLURM_CONF=$dir/slurm.conf timeout 10 scancel --quiet --user "$(id -un)" 2>/dev/null || true
  fi
  local pids
  pids=$(ours "$dir")
  [ -z "$pids" ] && return 0
  # shellcheck disable=SC2086
  kill -TERM $pids 2>/dev/null || true
  for _ in $(seq 1 50); do
    pids=$(ours "$dir")
    [ -z "$pids" ] && return 0
    sleep 0.1
  done
  # shellcheck disable=SC2086
  kill -KILL $pids 2>/dev/null || true
  echo "local-cluster: killed (SIGKILL) $pids after 5 s" >&2
}

case "${1:-}" in
  install) install ;;
  start) [ $# = 2 ] || die "usage: $0 start DIR"; start "$2" ;;
  stop) [ $# = 2 ] || die "usage: $0 stop DIR"; stop "$2" ;;
  *) echo "usage: $0 install | start DIR | stop DIR" >&2; exit 2 ;;
esac
