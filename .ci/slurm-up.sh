#!/usr/bin/env bash
# Starts a real single-node Slurm on this machine from the distribution's packages, as root,
# without systemd (the recipe measured in ../shared/FACTS.md), for the ignored verification
# case `cluster_slurm` (`cargo test --release --test verification cluster_slurm -- --ignored`).
#
#   .ci/slurm-up.sh          # install if needed, write the config, start munged, slurmctld, slurmd
#   .ci/slurm-up.sh down     # stop the daemons this script started (by their pid files)
#
# State, spool, logs and pid files live under $SLURM_UP_DIR (default /tmp/capsule-slurm); the
# configuration is /etc/slurm/slurm.conf (written only when it is absent or was written by this
# script). One node (this host, all its CPUs, 90 % of its memory), one default partition `debug`.
set -euo pipefail

STATE="${SLURM_UP_DIR:-/tmp/capsule-slurm}"
CONF=/etc/slurm/slurm.conf
MARK="# written by capsule-lbm .ci/slurm-up.sh"

stop() {
    for d in slurmd slurmctld; do
        if [ -s "$STATE/$d.pid" ]; then
            pid=$(cat "$STATE/$d.pid")
            kill "$pid" 2>/dev/null && echo "stopped $d ($pid)" || true
            rm -f "$STATE/$d.pid"
        fi
    done
}

if [ "${1:-}" = down ]; then
    stop
    exit 0
fi

if [ "$(id -u)" != 0 ]; then
    echo "slurm-up: must run as root (it installs packages and starts daemons)" >&2
    exit 1
fi

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y slurm-wlm munge
fi

# munge: a key, ownership, the daemon (once).
mkdir -p /etc/munge /run/munge /var/log/munge /var/lib/munge
[ -e /etc/munge/munge.key ] || mungekey --create
chown -R munge:munge /etc/munge /run/munge /var/log/munge /var/lib/munge
chmod 0700 /etc/munge
if ! munge -n </dev/null >/dev/null 2>&1; then
    su -s /bin/sh munge -c /usr/sbin/munged
    sleep 1
fi
munge -n </dev/null | unmunge >/dev/null

# slurm.conf: this host, its CPUs, 90 % of its memory.
host=$(hostname)
cpus=$(nproc)
mem=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)
mkdir -p "$STATE/spool/d" "$STATE/spool/ctld" /etc/slurm
if [ -e "$CONF" ] && ! grep -qF "$MARK" "$CONF"; then
    echo "slurm-up: $CONF exists and was not written by this script; leaving it alone" >&2
else
    cat >"$CONF" <<EOF
$MARK
ClusterName=capsule
SlurmctldHost=$host
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$STATE/spool/ctld
SlurmdSpoolDir=$STATE/spool/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
KillWait=10
MinJobAge=600
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
fi

# The daemons (they daemonise); a running one is left alone.
running() { [ -s "$STATE/$1.pid" ] && kill -0 "$(cat "$STATE/$1.pid")" 2>/dev/null; }
running slurmctld || slurmctld
running slurmd || slurmd

# Up when the node is idle (or already running jobs).
for _ in $(seq 60); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -Eq 'idle|mixed|alloc'; then
        sinfo
        exit 0
    fi
    sleep 1
done
echo "slurm-up: the node did not come up in 60 s; see $STATE/slurmctld.log and $STATE/slurmd.log" >&2
sinfo >&2 || true
exit 1
