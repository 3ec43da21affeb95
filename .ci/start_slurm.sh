#!/usr/bin/env bash
# CI: bring up a one-node SLURM cluster on this machine, so tests/workflow/test_slurm_profile.py can run
# the DAG through workflow/profiles/slurm.
#
# Idempotent: returns at once when the node already answers `sinfo` as idle; otherwise installs the
# Debian packages if missing (slurmctld, slurmd, slurm-client, munge; SLURM 22.05 on bookworm),
# writes /etc/slurm/slurm.conf (and a munge key if none), starts munged, slurmctld and slurmd, and
# waits until the node is idle. Needs root on a Debian/Ubuntu machine with apt-get.
#
# The cluster has no accounting database (AccountingStorageType=accounting_storage/none), so
# `sacct` does not work: the profile polls with `squeue`, which sees finished jobs for MinJobAge
# seconds, hence the large MinJobAge below.
#
# Environment (all optional):
#   SLURM_START_TIMEOUT  seconds to wait for the node to become idle (default 60)
#   SLURM_MEM_RESERVE_MB memory left to the OS, not offered to jobs (default 1024)
set -euo pipefail

TIMEOUT="${SLURM_START_TIMEOUT:-60}"
RESERVE_MB="${SLURM_MEM_RESERVE_MB:-1024}"
CONF=/etc/slurm/slurm.conf
LOGDIR=/var/log/slurm
NODE="$(hostname -s)"

die() { echo "start_slurm.sh: error: $*" >&2; exit 1; }

node_state() {
    # The node's state as sinfo reports it (idle, mixed, down*, ...); empty when slurmctld is not
    # answering (sinfo alone retries for ~10 s before it gives up, hence the timeout).
    timeout 3 sinfo --noheader --nodes="$NODE" --format=%T 2>/dev/null | head -n 1 || true
}

node_ready() {
    case "$(node_state)" in
        idle|mixed|allocated|completing) return 0 ;;
        *) return 1 ;;
    esac
}

# /proc, not kill -0: a user other than root may not signal the root-owned daemons.
running() { [ -f "$1" ] && [ -d "/proc/$(cat "$1")" ]; }

# Already up? (A stale pid file of ours means slurmctld is down: no need to ask sinfo.)
if command -v sinfo >/dev/null 2>&1 && { [ ! -f /run/slurmctld.pid ] || running /run/slurmctld.pid; } \
        && node_ready; then
    echo "start_slurm.sh: SLURM already running, node $NODE is $(node_state)"
    exit 0
fi

[ "$(id -u)" -eq 0 ] || die "SLURM is not running and starting it needs root (running as $(id -un))"

# 1. Packages (skipped when all are present).
missing=()
for cmd in slurmctld slurmd sinfo munged; do
    command -v "$cmd" >/dev/null 2>&1 || [ -x "/usr/sbin/$cmd" ] || missing+=("$cmd")
done
if [ "${#missing[@]}" -gt 0 ]; then
    command -v apt-get >/dev/null 2>&1 || die "missing ${missing[*]} and no apt-get to install them"
    echo "start_slurm.sh: installing slurmctld slurmd slurm-client munge (missing: ${missing[*]})"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq || die "apt-get update failed"
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null \
        || die "apt-get install of the SLURM packages failed"
fi
export PATH="$PATH:/usr/sbin"

# 2. Munge: a key (the Debian package normally writes one) and the daemon, as user munge.
if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile=/etc/munge/munge.key || die "could not create /etc/munge/munge.key"
    chown munge:munge /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge
chmod 0755 /run/munge
if ! munge -n </dev/null >/dev/null 2>&1; then
    runuser -u munge -- munged || die "munged did not start (see /var/log/munge/munged.log)"
    for _ in $(seq 1 20); do munge -n </dev/null >/dev/null 2>&1 && break; sleep 0.25; done
    munge -n </dev/null >/dev/null 2>&1 || die "munged started but does not answer (see /var/log/munge/munged.log)"
fi

# 3. slurm.conf for one node: this host, all its CPUs, its memory minus a reserve for the OS.
cpus="$(nproc)"
mem_mb="$(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo)"
real_mb=$(( mem_mb - RESERVE_MB ))
[ "$real_mb" -gt 0 ] || die "only ${mem_mb} MB of memory, less than SLURM_MEM_RESERVE_MB=${RESERVE_MB}"
mkdir -p /etc/slurm "$LOGDIR" /var/spool/slurmctld /var/spool/slurmd
new_conf="$(cat <<EOF
# Written by .ci/start_slurm.sh: a one-node cluster for CI (rewritten on every start).
ClusterName=fastsegm-ci
SlurmctldHost=${NODE}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=${LOGDIR}/slurmctld.log
SlurmdLogFile=${LOGDIR}/slurmd.log
# No cgroups in containers: track processes through /proc, bind no tasks.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
# No accounting database: sacct does not work, the profile polls with squeue instead.
AccountingStorageType=accounting_storage/none
# squeue shows a finished job for MinJobAge seconds; the plugin needs >= 3x its poll interval.
MinJobAge=600
# Schedule cores and memory separately, so that small jobs share the node.
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
NodeName=${NODE} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${real_mb} State=UNKNOWN
PartitionName=ci Nodes=${NODE} Default=YES MaxTime=INFINITE State=UP
EOF
)"
conf_changed=0
if [ ! -f "$CONF" ] || [ "$(cat "$CONF")" != "$new_conf" ]; then
    printf '%s\n' "$new_conf" > "$CONF.tmp"
    mv "$CONF.tmp" "$CONF"
    conf_changed=1
fi

# 4. Daemons. A daemon already running with an old configuration is told to re-read it.
if running /run/slurmctld.pid; then
    [ "$conf_changed" -eq 0 ] || scontrol reconfigure || die "scontrol reconfigure failed"
else
    slurmctld -c || die "slurmctld did not start (see ${LOGDIR}/slurmctld.log)"
fi
running /run/slurmd.pid || slurmd || die "slurmd did not start (see ${LOGDIR}/slurmd.log)"

# 5. Wait for the node; a node left down/drained by an earlier run is returned to service.
deadline=$(( SECONDS + TIMEOUT ))
until node_ready; do
    case "$(node_state)" in
        down*|drain*|drained*) scontrol update nodename="$NODE" state=resume 2>/dev/null || true ;;
    esac
    if [ "$SECONDS" -ge "$deadline" ]; then
        echo "start_slurm.sh: node $NODE state after ${TIMEOUT}s: '$(node_state)'" >&2
        tail -n 20 "${LOGDIR}/slurmctld.log" "${LOGDIR}/slurmd.log" >&2 || true
        die "SLURM node $NODE is not idle after ${TIMEOUT}s (logs above)"
    fi
    sleep 0.5
done
echo "start_slurm.sh: node $NODE is $(node_state) (CPUs=${cpus}, RealMemory=${real_mb} MB)"
