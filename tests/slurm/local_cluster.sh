#!/usr/bin/env bash
# A throwaway single-node SLURM cluster for the test suite (issue 8).
#
#   tests/slurm/local_cluster.sh start DIR   install (if needed), configure and start it in DIR
#   tests/slurm/local_cluster.sh stop DIR    cancel its jobs, stop exactly the daemons it started
#   tests/slurm/local_cluster.sh status DIR  sinfo/squeue of the cluster in DIR
#
# Contract
# - Needs root on Debian: installs the packages `slurm-wlm` and `munge` with apt-get when
#   slurmctld/slurmd/munged are missing. Exit code 77 (and a message naming the reason on
#   stderr) means "cannot run a cluster on this machine" (not root, no apt-get, apt failed):
#   callers skip. Any other non-zero code is a real failure; the daemons' logs are in DIR/log.
# - Everything lives in DIR: slurm.conf, munge key/socket, state, spool, pid and log files.
#   The cluster changes nothing under /etc (what the packages install aside; during apt-get a
#   temporary /usr/sbin/policy-rc.d keeps their services from starting). Clients reach the cluster through SLURM_CONF, written to
#   DIR/env.sh (`source DIR/env.sh`; `start` also prints it on stdout), which also puts
#   wrappers of the client commands (DIR/bin) first on PATH, see write_client_wrappers.
# - The node is sized from the machine: CPUs = nproc, RealMemory = MemTotal minus a reserve.
#   Ports are the first free localhost ports from 6817 on, so two clusters can coexist. All
#   traffic goes to 127.0.0.1.
# - `stop` stops only the processes whose pids are in DIR/run/*.pid (checked against the
#   program name first), plus job step daemons (slurmstepd) that carry this cluster's
#   SLURM_CONF in their environment. `start` stops what it started if anything fails.
# - MinJobAge=600 keeps finished jobs visible to squeue/scontrol, so the Snakemake SLURM
#   plugin can use `squeue` as its status command (there is no accounting database).
set -euo pipefail

readonly EXIT_UNSUPPORTED=77       # "skip" for the callers (automake's convention)
readonly READY_TIMEOUT_S=${LOCAL_CLUSTER_TIMEOUT:-60}  # wait for the node to become idle
readonly STOP_TIMEOUT_S=15         # wait for a daemon to exit after SIGTERM, then SIGKILL
readonly MEM_RESERVE_MB=512        # memory kept back from RealMemory for the OS and daemons
readonly MIN_JOB_AGE_S=600         # finished jobs stay in squeue this long (plugin needs it)

usage() {
    echo "usage: $0 {start|stop|status} DIR" >&2
    exit 2
}

log() { echo "local_cluster: $*" >&2; }

unsupported() {
    log "cannot start a local SLURM cluster: $*"
    exit "$EXIT_UNSUPPORTED"
}

[[ $# -eq 2 ]] || usage
readonly ACTION=$1
if [[ $ACTION == start && $(id -u) -ne 0 ]]; then
    unsupported "it needs root (slurmd runs jobs as their users; SlurmUser=root); running as $(id -un)"
fi
mkdir -p "$2"
DIR=$(cd "$2" && pwd)
readonly DIR
readonly CONF=$DIR/etc/slurm.conf
readonly RUN=$DIR/run
readonly LOGDIR=$DIR/log
readonly MUNGE_SOCKET=$DIR/munge/munge.socket.2

# --- process control -------------------------------------------------------------------

# pid_of NAME -> prints the pid recorded in RUN/NAME.pid if that process is alive and is NAME
pid_of() {
    local name=$1 pidfile=$RUN/$1.pid pid
    [[ -s $pidfile ]] || return 1
    pid=$(tr -dc '0-9' <"$pidfile")
    [[ -n $pid && -r /proc/$pid/cmdline ]] || return 1
    # guard against a recycled pid: the process must be the program we started
    local argv0
    argv0=$(tr '\0' '\n' <"/proc/$pid/cmdline" | head -n 1)
    [[ ${argv0##*/} == "$name" ]] || return 1
    echo "$pid"
}

stop_pid() {  # stop_pid PID LABEL
    local pid=$1 label=$2 i
    kill -TERM "$pid" 2>/dev/null || return 0
    for ((i = 0; i < STOP_TIMEOUT_S * 10; i++)); do
        kill -0 "$pid" 2>/dev/null || { log "stopped $label (pid $pid)"; return 0; }
        sleep 0.1
    done
    log "$label (pid $pid) ignored SIGTERM for ${STOP_TIMEOUT_S}s; sending SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
}

# job step daemons outlive slurmd; ours are the ones whose environment names our slurm.conf
our_stepds() {
    local p
    for p in /proc/[0-9]*; do
        [[ -r $p/cmdline ]] || continue
        tr '\0' ' ' <"$p/cmdline" 2>/dev/null | grep -q '^slurmstepd' || continue
        tr '\0' '\n' <"$p/environ" 2>/dev/null | grep -qx "SLURM_CONF=$CONF" || continue
        echo "${p#/proc/}"
    done
}

do_stop() {
    local name pid
    if pid_of slurmctld >/dev/null; then
        # cancel whatever still runs so no job step survives the cluster
        SLURM_CONF=$CONF timeout 10 scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
    fi
    for name in slurmd slurmctld munged; do
        if pid=$(pid_of "$name"); then
            stop_pid "$pid" "$name"
        fi
        rm -f "$RUN/$name.pid"
    done
    for pid in $(our_stepds); do
        stop_pid "$pid" "slurmstepd"
    done
}

# --- installation ----------------------------------------------------------------------

ensure_installed() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
        && command -v munged >/dev/null && command -v sinfo >/dev/null; then
        return 0
    fi
    command -v apt-get >/dev/null || unsupported "slurm-wlm/munge are not installed and apt-get is not available (not a Debian machine)"
    log "installing slurm-wlm and munge with apt-get (log: $LOGDIR/apt.log)"
    export DEBIAN_FRONTEND=noninteractive
    # keep the packages' own services (system munge, slurmd) from being started by apt:
    # a policy-rc.d that denies every start, only for the install and only if none exists
    local policy=/usr/sbin/policy-rc.d own_policy=0
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && own_policy=1
    fi
    local ok=1
    { apt-get install -y -q --no-install-recommends slurm-wlm munge \
        || { apt-get update -q && apt-get install -y -q --no-install-recommends slurm-wlm munge; }; } \
        >"$LOGDIR/apt.log" 2>&1 || ok=0
    ((own_policy)) && rm -f "$policy"
    if ((!ok)); then
        tail -n 5 "$LOGDIR/apt.log" >&2 || true
        unsupported "apt-get install slurm-wlm munge failed (see $LOGDIR/apt.log)"
    fi
}

# --- configuration ---------------------------------------------------------------------

port_is_free() {  # nothing listens on localhost:PORT
    ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

free_ports() {  # prints two free ports from 6817 on
    local p found=()
    for ((p = 6817; p < 6999 && ${#found[@]} < 2; p++)); do
        port_is_free "$p" && found+=("$p")
    done
    [[ ${#found[@]} -eq 2 ]] || { log "no free port in 6817-6998"; return 1; }
    echo "${found[@]}"
}

write_config() {
    local host cpus mem_mb ports ctld_port slurmd_port
    host=$(hostname -s)
    cpus=$(nproc)
    mem_mb=$(( $(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo) - MEM_RESERVE_MB ))
    if ((mem_mb < 256)); then
        log "too little memory for a node: ${mem_mb} MB after the ${MEM_RESERVE_MB} MB reserve"
        return 1
    fi
    ports=$(free_ports) || return 1
    read -r ctld_port slurmd_port <<<"$ports"
    mkdir -p "$DIR/etc" "$DIR/state" "$DIR/spool" "$DIR/munge"
    cat >"$CONF" <<EOF
# single-node test cluster written by tests/slurm/local_cluster.sh; lives in $DIR
ClusterName=microdomains-ci
SlurmctldHost=${host}(127.0.0.1)
SlurmctldPort=${ctld_port}
SlurmdPort=${slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${MUNGE_SOCKET}
StateSaveLocation=${DIR}/state
SlurmdSpoolDir=${DIR}/spool
SlurmctldPidFile=${RUN}/slurmctld.pid
SlurmdPidFile=${RUN}/slurmd.pid
SlurmctldLogFile=${LOGDIR}/slurmctld.log
SlurmdLogFile=${LOGDIR}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
ReturnToService=2
# trust the node line below instead of draining the node over small hardware differences
SlurmdParameters=config_overrides
# finished jobs stay visible to squeue/scontrol (the plugin's squeue status command)
MinJobAge=${MIN_JOB_AGE_S}
InactiveLimit=0
KillWait=5
NodeName=${host} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${mem_mb} State=UNKNOWN
PartitionName=debug Nodes=${host} Default=YES MaxTime=INFINITE State=UP
EOF
    write_client_wrappers
    printf 'export SLURM_CONF=%q\nexport PATH=%q:"$PATH"\n' "$CONF" "$DIR/bin" >"$DIR/env.sh"
    log "node ${host}: ${cpus} CPUs, ${mem_mb} MB; slurmctld port ${ctld_port}, slurmd port ${slurmd_port}"
}

# The SLURM executor's job step (snakemake-executor-plugin-slurm-jobstep 0.6) drops every
# SLURM_* variable, SLURM_CONF included, before its nested `srun`. A real cluster has its
# slurm.conf in /etc/slurm; this one lives in DIR, so DIR/bin holds client wrappers that
# set SLURM_CONF, and env.sh puts DIR/bin first on PATH (PATH reaches the job steps).
write_client_wrappers() {
    local tool real
    mkdir -p "$DIR/bin"
    for tool in srun sbatch squeue sinfo scontrol scancel sacct salloc; do
        # the real program: the first on PATH that is not one of our wrappers
        real=$(type -P -a "$tool" | grep -v -x -F "$DIR/bin/$tool" | head -n 1) || true
        [[ -n $real ]] || continue
        printf '#!/bin/sh\nSLURM_CONF=%q exec %q "$@"\n' "$CONF" "$real" >"$DIR/bin/$tool"
        chmod 755 "$DIR/bin/$tool"
    done
}

# --- start -----------------------------------------------------------------------------

wait_for_pidfile() {  # wait_for_pidfile NAME: the daemon wrote its pid file and is alive
    local name=$1 i
    for ((i = 0; i < 100; i++)); do
        pid_of "$name" >/dev/null && return 0
        sleep 0.1
    done
    log "$name did not start (log: $LOGDIR/$name.log)"
    tail -n 20 "$LOGDIR/$name.log" >&2 2>/dev/null || true
    return 1
}

do_start() {
    mkdir -p "$RUN" "$LOGDIR"
    chmod 700 "$DIR"
    if pid_of slurmctld >/dev/null || pid_of slurmd >/dev/null || pid_of munged >/dev/null; then
        log "a cluster is already running in $DIR; stop it first"
        return 1
    fi
    ensure_installed
    # from here on, a failure stops whatever was started
    trap 'rc=$?; if ((rc != 0 && rc != EXIT_UNSUPPORTED)); then log "start failed; stopping"; do_stop; fi' EXIT
    write_config
    export SLURM_CONF=$CONF

    if [[ ! -s $DIR/munge/munge.key ]]; then
        dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
        chmod 400 "$DIR/munge/munge.key"
    fi
    munged --force --socket="$MUNGE_SOCKET" --key-file="$DIR/munge/munge.key" \
        --pid-file="$RUN/munged.pid" --log-file="$LOGDIR/munged.log" \
        --seed-file="$DIR/munge/munged.seed"
    wait_for_pidfile munged
    # slurmctld -i: ignore state left in DIR by an earlier run (always a fresh cluster)
    slurmctld -i -f "$CONF"
    wait_for_pidfile slurmctld
    slurmd -f "$CONF" -N "$(hostname -s)"
    wait_for_pidfile slurmd

    local i state=""
    for ((i = 0; i < READY_TIMEOUT_S * 2; i++)); do
        state=$(sinfo --noheader --responding --format=%t 2>/dev/null | head -n 1 || true)
        [[ $state == idle ]] && break
        sleep 0.5
    done
    if [[ $state != idle ]]; then
        log "node not idle after ${READY_TIMEOUT_S}s (state '${state}'); logs in $LOGDIR"
        sinfo -N -l >&2 || true
        tail -n 20 "$LOGDIR/slurmctld.log" "$LOGDIR/slurmd.log" >&2 || true
        return 1
    fi
    trap - EXIT
    log "cluster up in $DIR ($(sinfo --noheader --format='%P %D nodes %c CPUs %m MB %t'))"
    cat "$DIR/env.sh"
}

do_status() {
    export SLURM_CONF=$CONF
    sinfo && squeue
}

case $ACTION in
    start) do_start ;;
    stop) do_stop ;;
    status) do_status ;;
    *) usage ;;
esac
