#!/usr/bin/env bash
# A one-node SLURM cluster on localhost (munge + slurmctld + slurmd), for the cluster
# tests (tests/test_cluster.py, `make test-cluster`) and for trying the SLURM launcher.
#
#   experiments/cluster/local_slurm.sh install   apt-get install slurm-wlm munge, if missing (root)
#   experiments/cluster/local_slurm.sh start     start the daemons, wait until the node is idle
#   experiments/cluster/local_slurm.sh stop      cancel every job, stop what `start` started
#   experiments/cluster/local_slurm.sh status    exit 0 if all three daemons run, 3 if none, 4 if some
#   experiments/cluster/local_slurm.sh env       print `export SLURM_CONF=…` for the clients
#
# Everything it writes (slurm.conf, munge key and socket, spool, state, logs, pid files)
# lives in $LOCAL_SLURM_DIR (default /tmp/uavmec-slurm); nothing under /etc or /run is
# used, so it does not collide with a system munge or SLURM. Clients (sbatch, sinfo, the
# submitit launcher) find the cluster through SLURM_CONF=$LOCAL_SLURM_DIR/slurm.conf.
# Settings (environment): LOCAL_SLURM_DIR, LOCAL_SLURM_PORT (slurmctld; slurmd gets +1,
# default 16817), LOCAL_SLURM_CPUS (default 2), LOCAL_SLURM_TIMEOUT (seconds per wait,
# default 60), LOCAL_SLURM_NICE (the daemons and so the jobs run at this nice, default 19).
# Every wait has a timeout; a failed start prints why (and the daemon's log) and stops
# whatever it had started. `stop` kills only the processes named by its own pid files
# (checked against their command line) and the job processes of this cluster.
set -euo pipefail

DIR=${LOCAL_SLURM_DIR:-/tmp/uavmec-slurm}
CTLD_PORT=${LOCAL_SLURM_PORT:-16817}
SLURMD_PORT=$((CTLD_PORT + 1))
CPUS=${LOCAL_SLURM_CPUS:-2}
TIMEOUT=${LOCAL_SLURM_TIMEOUT:-60}
NICE=${LOCAL_SLURM_NICE:-19}
NODE=$(hostname -s)
CONF=$DIR/slurm.conf
SOCKET=$DIR/munge/munge.socket
export SLURM_CONF=$CONF
BINS=(munged munge unmunge slurmctld slurmd sinfo sbatch srun scontrol squeue scancel)

say() { echo "local_slurm: $*"; }
die() { echo "local_slurm: error: $*" >&2; exit 1; }

missing_bins() {
  local b out=()
  for b in "${BINS[@]}"; do command -v "$b" >/dev/null 2>&1 || out+=("$b"); done
  echo "${out[*]:-}"
}

# pid of daemon $1 (munged|slurmctld|slurmd) if its pid file names a live process whose
# command line is that daemon started on this $DIR; nothing otherwise
pid_of() {
  local f=$DIR/$1.pid pid
  [[ -s $f ]] || return 0
  pid=$(<"$f")
  [[ $pid =~ ^[0-9]+$ ]] && [[ -r /proc/$pid/cmdline ]] || return 0
  tr '\0' ' ' <"/proc/$pid/cmdline" | grep -q -- "$1.*$DIR/" && echo "$pid"
  return 0
}

# wait_for <seconds> <command…>: 0 as soon as the command succeeds, 1 after the timeout
wait_for() {
  local limit=$1; shift
  local end=$((SECONDS + limit))
  while ((SECONDS < end)); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 0.5
  done
  return 1
}

port_in_use() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
munge_ok() { timeout 5 munge -n -S "$SOCKET" | timeout 5 unmunge -S "$SOCKET"; }
ctld_ok() { timeout 5 scontrol ping | grep -q UP; }
node_state() { timeout 5 sinfo -h -n "$NODE" -o %T 2>/dev/null | head -n1; }
node_idle() { [[ $(node_state) == idle ]]; }
node_up() { [[ $(node_state) =~ ^(idle|mixed|allocated|completing)$ ]]; }  # busy is fine too
no_jobs() { [[ -z $(timeout 5 squeue -h -o %A 2>/dev/null) ]]; }

log_tail() {
  local f=$DIR/log/$1.log
  [[ -f $f ]] && { echo "--- last lines of $f:" >&2; tail -n 15 "$f" >&2; }
  return 0
}

fail_start() {  # <why> <log name>: report, stop what was started, exit 1
  echo "local_slurm: error: cannot start the local SLURM cluster: $1" >&2
  [[ -n ${2:-} ]] && log_tail "$2"
  do_stop >/dev/null 2>&1 || true
  exit 1
}

write_conf() {
  local mem
  mem=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.8}' /proc/meminfo)
  cat >"$CONF" <<EOF
# written by experiments/cluster/local_slurm.sh: one node ($NODE, $CPUS CPUs), partition debug
ClusterName=uavmec-local
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET,cred_expire=10
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/log/jobcomp.log
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=5,bf_interval=5
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
JobRequeue=1
KillWait=5
InactiveLimit=0
MinJobAge=600
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
}

do_install() {
  local miss
  miss=$(missing_bins)
  if [[ -z $miss ]]; then say "slurm-wlm and munge are installed"; return 0; fi
  [[ $(id -u) == 0 ]] || die "missing $miss; installing slurm-wlm and munge needs root (apt-get)"
  command -v apt-get >/dev/null || die "missing $miss and no apt-get: install SLURM and munge yourself"
  say "installing slurm-wlm munge (missing: $miss)"
  export DEBIAN_FRONTEND=noninteractive
  timeout 600 apt-get update -q || die "apt-get update failed or timed out"
  timeout 900 apt-get install -y -q slurm-wlm munge || die "apt-get install slurm-wlm munge failed"
  miss=$(missing_bins)
  [[ -z $miss ]] || die "still missing after apt-get install: $miss"
}

do_start() {
  local miss
  miss=$(missing_bins)
  [[ -z $miss ]] || die "cannot start: missing $miss (run \`$0 install\`)"
  [[ $(id -u) == 0 ]] || die "cannot start: slurmd must run as root (this is uid $(id -u))"
  local m c d
  m=$(pid_of munged) c=$(pid_of slurmctld) d=$(pid_of slurmd)
  if [[ -n $m && -n $c && -n $d ]] && node_up; then
    say "already running (node $NODE $(node_state)); export SLURM_CONF=$CONF"
    return 0
  fi
  if [[ -n $m$c$d ]]; then say "partly running: restarting"; do_stop; fi
  for p in "$CTLD_PORT" "$SLURMD_PORT"; do
    port_in_use "$p" && die "cannot start: port $p is in use (another SLURM?); set LOCAL_SLURM_PORT"
  done

  mkdir -p "$DIR"/{munge,state,spool,log}
  chmod 0700 "$DIR" "$DIR/munge"
  rm -rf "${DIR:?}/state/"* "${DIR:?}/spool/"*   # a fresh cluster: no jobs left from an earlier one
  : >"$DIR/log/jobcomp.log"                       # one line per job end or requeue, this cluster only
  if [[ ! -s $DIR/munge/munge.key ]]; then
    (umask 077; head -c 1024 /dev/urandom >"$DIR/munge/munge.key")
  fi
  chmod 0400 "$DIR/munge/munge.key"
  write_conf

  nice -n "$NICE" munged --force --socket="$SOCKET" --key-file="$DIR/munge/munge.key" \
    --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/munge/munged.seed" >>"$DIR/log/start.log" 2>&1 \
    || fail_start "munged exited with an error" munged
  wait_for "$TIMEOUT" munge_ok || fail_start "munge does not answer on $SOCKET after ${TIMEOUT}s" munged

  nice -n "$NICE" slurmctld -f "$CONF" >>"$DIR/log/start.log" 2>&1 \
    || fail_start "slurmctld exited with an error" slurmctld
  wait_for "$TIMEOUT" ctld_ok \
    || fail_start "slurmctld does not answer \`scontrol ping\` after ${TIMEOUT}s" slurmctld

  nice -n "$NICE" slurmd -f "$CONF" >>"$DIR/log/start.log" 2>&1 \
    || fail_start "slurmd exited with an error" slurmd
  wait_for "$TIMEOUT" node_idle \
    || fail_start "node $NODE is '$(node_state)', not idle, after ${TIMEOUT}s" slurmd
  say "up: node $NODE idle ($CPUS CPUs, partition debug), state in $DIR"
  say "clients: export SLURM_CONF=$CONF"
}

# processes of this cluster's jobs (their environment names our slurm.conf), excluding us
job_pids() {
  local p env
  for p in /proc/[0-9]*; do
    p=${p#/proc/}
    [[ $p == "$$" || $p == "$BASHPID" ]] && continue
    env=$( { tr '\0' '\n' <"/proc/$p/environ"; } 2>/dev/null ) || continue
    grep -qx "SLURM_CONF=$CONF" <<<"$env" || continue
    # only processes started under slurmd (SLURM_JOB_ID set), not the clients that use the cluster
    grep -q "^SLURM_JOB_ID=" <<<"$env" && echo "$p"
  done
  return 0
}

stop_pid() {  # <name>: TERM, wait, KILL
  local pid
  pid=$(pid_of "$1")
  [[ -n $pid ]] || { rm -f "$DIR/$1.pid"; return 0; }
  kill -TERM "$pid" 2>/dev/null || true
  if ! wait_for 15 test ! -e "/proc/$pid"; then
    say "$1 ($pid) did not stop after 15 s: SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
    wait_for 5 test ! -e "/proc/$pid" || echo "local_slurm: warning: $1 ($pid) still alive" >&2
  fi
  rm -f "$DIR/$1.pid"
  say "stopped $1 ($pid)"
}

do_stop() {
  if [[ -n $(pid_of slurmctld) ]]; then
    local jobs
    jobs=$(timeout 10 squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ')
    if [[ -n ${jobs// /} ]]; then
      say "cancelling jobs: $jobs"
      # shellcheck disable=SC2086
      timeout 10 scancel $jobs 2>/dev/null || true
      wait_for 30 no_jobs || echo "local_slurm: warning: jobs still listed after 30 s" >&2
    fi
  fi
  stop_pid slurmd
  stop_pid slurmctld
  local left
  left=$(job_pids | tr '\n' ' ')
  if [[ -n ${left// /} ]]; then
    say "killing leftover job processes: $left"
    # shellcheck disable=SC2086
    kill -KILL $left 2>/dev/null || true
  fi
  stop_pid munged
  rm -f "$SOCKET" "$SOCKET.lock"
  say "stopped (logs kept in $DIR/log)"
}

do_status() {
  local m c d n=0
  m=$(pid_of munged) c=$(pid_of slurmctld) d=$(pid_of slurmd)
  for x in "munged:$m" "slurmctld:$c" "slurmd:$d"; do
    if [[ -n ${x#*:} ]]; then echo "${x%%:*}: running (pid ${x#*:})"; n=$((n + 1))
    else echo "${x%%:*}: not running"; fi
  done
  [[ -n $c ]] && echo "node $NODE: $(node_state)"
  ((n == 3)) && return 0
  ((n == 0)) && return 3
  return 4
}

case ${1:-} in
  install) do_install ;;
  start) do_start ;;
  stop) do_stop ;;
  status) do_status ;;
  env) echo "export SLURM_CONF=$CONF" ;;
  *) echo "usage: $0 install|start|stop|status|env" >&2; exit 2 ;;
esac
