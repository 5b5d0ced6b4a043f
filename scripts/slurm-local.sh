#!/usr/bin/env bash
# A single-node Slurm on this machine, for testing `rbcflow submit` on a real scheduler:
#   scripts/slurm-local.sh start    install slurm-wlm and munge if missing (Debian
#                                    packages, apt), write a configuration for this machine
#                                    under $RBCFLOW_SLURM_DIR (default /tmp/rbcflow-slurm),
#                                    start munged, slurmctld and slurmd, wait for the node
#   scripts/slurm-local.sh stop     stop the three daemons started by `start`
#   scripts/slurm-local.sh env      print the `export SLURM_CONF=...` the clients need
#   scripts/slurm-local.sh test     start, run the Slurm test of tests/system/slurm.rs (ignored
#                                    by default: `cargo test --release --test system slurm:: --
#                                    --ignored`), stop (also on failure)
# Needs root (apt-get, the daemons). Nothing outside $RBCFLOW_SLURM_DIR is configured:
# the clients find the configuration through $SLURM_CONF, /etc/slurm is left as it is.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

DIR="${RBCFLOW_SLURM_DIR:-/tmp/rbcflow-slurm}"
CONF="$DIR/slurm.conf"
MUNGE_SOCKET="$DIR/munge/munge.socket"
export SLURM_CONF="$CONF"

install_packages() {
    local missing=()
    command -v slurmctld >/dev/null 2>&1 || missing+=(slurm-wlm)
    command -v munged >/dev/null 2>&1 || missing+=(munge)
    if [ ${#missing[@]} -gt 0 ]; then
        echo "    installing ${missing[*]} (apt)"
        apt-get update -q >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
            "${missing[@]}" >/dev/null
    fi
}

write_config() {
    local host cpus mem
    host="$(hostname -s)"
    cpus="$(nproc)"
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
    mkdir -p "$DIR/state" "$DIR/spool" "$DIR/munge"
    cat >"$CONF" <<EOF
# Written by scripts/slurm-local.sh: one node, this machine, $cpus CPUs.
ClusterName=rbcflow-local
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=30
SlurmdTimeout=60
InactiveLimit=0
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

pid_alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

start() {
    install_packages
    write_config
    if ! pid_alive "$DIR/munged.pid"; then
        # Its own socket and pid file: a munged of the system, if any, is left alone.
        /usr/sbin/munged --force --socket="$MUNGE_SOCKET" --pid-file="$DIR/munged.pid" \
            --log-file="$DIR/munged.log" --seed-file="$DIR/munge/seed"
    fi
    pid_alive "$DIR/slurmctld.pid" || /usr/sbin/slurmctld -f "$CONF"
    pid_alive "$DIR/slurmd.pid" || /usr/sbin/slurmd -f "$CONF"
    local host
    host="$(hostname -s)"
    for _ in $(seq 1 60); do
        if sinfo -h -n "$host" -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "    slurm up: node $host $(sinfo -h -n "$host" -o '%T %c CPUs'), partition local; SLURM_CONF=$CONF"
            return 0
        fi
        sleep 1
    done
    echo "slurm did not come up; logs in $DIR:" >&2
    tail -n 20 "$DIR"/*.log >&2 || true
    return 1
}

stop() {
    for d in slurmd slurmctld munged; do
        if pid_alive "$DIR/$d.pid"; then
            kill "$(cat "$DIR/$d.pid")" || true
            for _ in $(seq 1 20); do
                pid_alive "$DIR/$d.pid" || break
                sleep 0.5
            done
        fi
        rm -f "$DIR/$d.pid"
    done
    echo "    slurm stopped"
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    env) echo "export SLURM_CONF=$CONF" ;;
    test)
        start
        trap stop EXIT
        start_s=$(date +%s)
        cargo test --release --test system slurm:: -- --ignored --nocapture
        echo "    slurm test: $(( $(date +%s) - start_s )) s"
        ;;
    *)
        echo "usage: $0 start|stop|env|test" >&2
        exit 2
        ;;
esac
