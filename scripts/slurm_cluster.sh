#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests/slurm.rs (CI calls `start` after
# installing slurm-wlm and munge; a developer may too). `start` writes a slurm.conf for this
# host's name, CPU count and memory, starts munged, slurmctld and slurmd, and waits until the
# node is idle; `stop` stops what `start` started (by the PIDs it recorded).
#
#   scripts/slurm_cluster.sh start|stop|status
set -euo pipefail

STATE=/run/ascentmc-slurm
CONF=/etc/slurm/slurm.conf

need_root() {
    if [ "$(id -u)" != 0 ]; then
        echo "slurm_cluster.sh: must run as root (it writes /etc/slurm and starts daemons)" >&2
        exit 2
    fi
}

start() {
    need_root
    for b in munged slurmctld slurmd sinfo sbatch; do
        command -v "$b" >/dev/null || { echo "slurm_cluster.sh: $b not found (apt-get install slurm-wlm munge)" >&2; exit 2; }
    done
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then
        echo "slurm: already up ($(sinfo -h -o '%n %T %c CPUs'))"
        return 0
    fi
    mkdir -p "$STATE"
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 1024 ))
    [ "$mem" -gt 512 ] || mem=512

    # munge: a key owned by munge, mode 400; the daemon as user munge.
    mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
    chmod 400 /etc/munge/munge.key
    chmod 700 /etc/munge
    if ! pgrep -x munged >/dev/null; then
        su -s /bin/sh munge -c "munged --force"
    fi
    pgrep -x munged > "$STATE/munged.pid"

    mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
    chown slurm:slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
    cat > "$CONF" <<CONF
# Written by scripts/slurm_cluster.sh: one node, this machine.
ClusterName=ascentmc
SlurmctldHost=$host
AuthType=auth/munge
SlurmUser=slurm
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld -i
    slurmd
    for _ in $(seq 1 60); do
        if sinfo -h -o %T 2>/dev/null | grep -q idle; then
            echo "slurm: up ($(sinfo -h -o '%n %T %c CPUs %m MiB'))"
            return 0
        fi
        sleep 1
    done
    echo "slurm_cluster.sh: the node did not come up idle in 60 s:" >&2
    sinfo >&2 || true
    tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
    exit 1
}

stop() {
    for p in slurmd slurmctld munged; do
        if [ -s "$STATE/$p.pid" ]; then
            local pid
            pid=$(head -n 1 "$STATE/$p.pid")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 1 50); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$STATE/$p.pid"
        fi
    done
    echo "slurm: stopped"
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    status) sinfo ;;
    *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
