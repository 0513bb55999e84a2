#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the Slurm tests and for a
# developer who wants to try `flapscape slurm` without a cluster.
#
#   .ci/slurm.sh start    install (Debian packages) if needed, configure,
#                         start munged, slurmctld and slurmd (no systemd),
#                         wait until `sinfo` shows the node idle; idempotent
#   .ci/slurm.sh stop     cancel our jobs, stop the three daemons
#   .ci/slurm.sh status   say whether the cluster answers
#
# Everything listens on 127.0.0.1 (the node's address, CommunicationParameters
# =NoInAddrAny). State, spool, logs and pid files live under $FLAPSCAPE_SLURM_DIR
# (default /var/lib/flapscape-slurm); the config is /etc/slurm/slurm.conf,
# which this script writes only when it is absent or one it wrote itself.
set -euo pipefail

DIR=${FLAPSCAPE_SLURM_DIR:-/var/lib/flapscape-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by flapscape .ci/slurm.sh"
MUNGE_SOCKET=/run/munge/munge.socket.2

log() { echo "slurm.sh: $*" >&2; }
die() { log "error: $*"; exit 1; }

# The pid in FILE if that process is alive (not a zombie) and is NAME.
live_pid() {
    local f=$1 name=$2 pid stat comm
    [[ -s $f ]] || return 1
    pid=$(<"$f")
    [[ $pid =~ ^[0-9]+$ ]] || return 1
    read -r stat comm < <(ps -o stat=,comm= -p "$pid" 2>/dev/null) || return 1
    [[ $stat != Z* && $comm == "$name"* ]] && echo "$pid"
}

install_packages() {
    local missing=()
    for cmd in slurmctld slurmd sbatch munged; do
        command -v "$cmd" >/dev/null || missing+=("$cmd")
    done
    ((${#missing[@]} == 0)) && return
    log "installing slurmctld slurmd slurm-client munge (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    local pkgs=(slurmctld slurmd slurm-client munge)
    # Refresh the package lists only when they are too old to install from.
    apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null 2>&1 || {
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends "${pkgs[@]}" >/dev/null
    }
}

write_config() {
    local node
    node=$(hostname -s)
    if [[ -e $CONF ]] && ! head -n1 "$CONF" | grep -qF "$MARK"; then
        die "$CONF exists and was not written by this script; not touching it"
    fi
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log" /etc/slurm
    # The node's real CPUs and memory, so slurmd does not drain it for
    # "low RealMemory"; the node is reached on the loopback address only.
    local hw
    hw=$(slurmd -C | head -n1 | sed -e "s/^NodeName=[^ ]*//")
    local tmp
    tmp=$(mktemp "$CONF.XXXXXX")
    cat >"$tmp" <<EOF
$MARK
ClusterName=flapscape
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=6817
SlurmdPort=6818
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdTimeout=60
# Finished jobs stay visible to squeue/scontrol this long (no accounting).
MinJobAge=600
NodeName=$node NodeAddr=127.0.0.1 NodeHostname=$node$hw State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
    chmod 644 "$tmp"
    mv "$tmp" "$CONF"
}

start_munge() {
    if [[ -S $MUNGE_SOCKET ]] && munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
        return
    fi
    if [[ ! -s /etc/munge/munge.key ]]; then
        log "creating a munge key"
        mungekey --create --keyfile=/etc/munge/munge.key
    fi
    chown munge:munge /etc/munge/munge.key
    chmod 600 /etc/munge/munge.key
    install -d -o munge -g munge -m 755 /run/munge
    install -d -o munge -g munge -m 700 /var/lib/munge /var/log/munge
    runuser -u munge -- munged --pid-file=/run/munge/munged.pid
    for _ in $(seq 50); do
        munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && return
        sleep 0.1
    done
    die "munged does not answer (see /var/log/munge/munged.log)"
}

node_state() {
    sinfo --noheader --format=%T 2>/dev/null | head -n1
}

start() {
    install_packages
    write_config
    start_munge
    if ! live_pid "$DIR/slurmctld.pid" slurmctld >/dev/null; then
        log "starting slurmctld"
        # -c: a fresh controller, no jobs recovered from an earlier run.
        slurmctld -c -i
    fi
    if ! live_pid "$DIR/slurmd.pid" slurmd >/dev/null; then
        log "starting slurmd"
        slurmd -N "$(hostname -s)"
    fi
    local state=""
    for _ in $(seq 120); do
        state=$(node_state)
        case $state in
            idle | mixed | allocated) log "node $(hostname -s) is $state"; return ;;
            drain* | down*)
                # A restart after an unclean stop: tell the controller it is back.
                scontrol update nodename="$(hostname -s)" state=resume 2>/dev/null || true ;;
        esac
        sleep 0.5
    done
    log "the node did not become idle (state: '${state:-no answer}'); logs:"
    tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 || true
    exit 1
}

stop_daemon() {
    local name=$1 pidfile=$2 pid
    pid=$(live_pid "$pidfile" "$name") || return 0
    kill "$pid"
    for _ in $(seq 100); do
        live_pid "$pidfile" "$name" >/dev/null || { log "stopped $name"; return 0; }
        sleep 0.1
    done
    log "$name ($pid) did not stop on TERM; sending KILL"
    kill -9 "$pid" 2>/dev/null || true
}

stop() {
    if live_pid "$DIR/slurmctld.pid" slurmctld >/dev/null; then
        # Cancel what is still queued or running, so no job step outlives slurmd.
        scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
        for _ in $(seq 50); do
            [[ -z $(squeue --noheader --states=PENDING,RUNNING,COMPLETING 2>/dev/null) ]] && break
            sleep 0.2
        done
    fi
    stop_daemon slurmd "$DIR/slurmd.pid"
    stop_daemon slurmctld "$DIR/slurmctld.pid"
    stop_daemon munged /run/munge/munged.pid
}

status() {
    if sinfo >/dev/null 2>&1; then
        sinfo
    else
        echo "no Slurm controller answers"
        return 1
    fi
}

case ${1:-} in
    start) start ;;
    stop) stop ;;
    status) status ;;
    *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
