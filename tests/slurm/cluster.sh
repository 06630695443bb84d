# A single-node Slurm cluster of its own (munged, slurmctld, slurmd on this host), for
# tests/slurm/run.sh and tools/slurm/bench-scale. Source it, then:
#
#   slurm_install          apt-get install slurmctld slurmd slurm-client munge if missing (root)
#   slurm_start DIR        configure and start the daemons with their state in DIR; exports SLURM_CONF
#   slurm_stop             cancel its jobs and stop the daemons it started (by their pids)
#
# Nothing outside DIR is configured or touched: the daemons get a private slurm.conf
# (SLURM_CONF), a private munge key and socket, free TCP ports and their own pid, state and
# log files, so a Slurm or munge already on the host is left alone. They run as root (the jobs
# too), with process tracking by /proc and no cgroup or task plugin, which works in containers.

slurm_install() {
    local missing=()
    command -v slurmctld >/dev/null || missing+=(slurmctld)
    command -v slurmd >/dev/null || missing+=(slurmd)
    command -v sbatch >/dev/null || missing+=(slurm-client)
    command -v munged >/dev/null || missing+=(munge)
    command -v python3 >/dev/null || missing+=(python3)
    [ ${#missing[@]} = 0 ] && return 0
    if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
        echo "slurm: needs ${missing[*]} (Debian: apt-get install --no-install-recommends ${missing[*]}, as root)" >&2
        return 2
    fi
    echo "slurm: installing ${missing[*]}"
    apt-get -o DPkg::Lock::Timeout=600 update -qq
    # policy-rc.d or no init: the packages' own services are not started; ours are.
    DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
}

# Waits up to $3 s for a line matching $2 in file $1, as it is written (tail -F; an event, not a
# poll of our own).
slurm_wait_line() {
    grep -q -m1 -E "$2" < <(timeout "$3" tail -n +1 -F "$1" 2>/dev/null)
}

slurm_start() {
    SLURM_DIR=$1
    if [ "$(id -u)" != 0 ]; then
        echo "slurm: the daemons run as root here: run as root" >&2
        return 2
    fi
    rm -rf "$SLURM_DIR"
    mkdir -p "$SLURM_DIR"/{state,spool,log}
    # munge: its key and socket in a folder of its own, which munged insists the munge user owns
    # and nobody else may write; /tmp, because munged checks every folder above its socket and
    # the checkout's may not suit it.
    SLURM_MUNGE=$(mktemp -d /tmp/hilbench-munge.XXXXXX)
    chmod 755 "$SLURM_MUNGE"
    head -c 1024 /dev/urandom > "$SLURM_MUNGE/munge.key"
    chmod 400 "$SLURM_MUNGE/munge.key"
    chown -R munge:munge "$SLURM_MUNGE"
    # munged returns once its daemon has created the socket (it daemonizes after initialising),
    # so the socket is there or munged failed.
    if ! runuser -u munge -- munged --socket="$SLURM_MUNGE/munge.sock" --key-file="$SLURM_MUNGE/munge.key" \
        --pid-file="$SLURM_MUNGE/munged.pid" --seed-file="$SLURM_MUNGE/seed" --log-file="$SLURM_MUNGE/munged.log" \
        || [ ! -S "$SLURM_MUNGE/munge.sock" ]; then
        echo "slurm: munged did not start:" >&2
        cat "$SLURM_MUNGE/munged.log" >&2
        return 1
    fi
    local host ports
    host=$(hostname -s)
    read -r -a ports < <(python3 -c 'import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
    export SLURM_CONF=$SLURM_DIR/slurm.conf
    cat > "$SLURM_CONF" <<CONF
ClusterName=hilbench
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=${ports[0]}
SlurmdPort=${ports[1]}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SLURM_MUNGE/munge.sock
StateSaveLocation=$SLURM_DIR/state
SlurmdSpoolDir=$SLURM_DIR/spool
SlurmctldPidFile=$SLURM_DIR/slurmctld.pid
SlurmdPidFile=$SLURM_DIR/slurmd.pid
SlurmctldLogFile=$SLURM_DIR/log/slurmctld.log
SlurmdLogFile=$SLURM_DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
$(slurmd -C | head -n 1) NodeHostname=$host NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=hilbench Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld -D >"$SLURM_DIR/log/slurmctld.out" 2>&1 &
    SLURM_CTLD_PID=$!
    slurmd -D >"$SLURM_DIR/log/slurmd.out" 2>&1 &
    SLURMD_PID=$!
    # The node is up when a job runs on it: srun blocks until slurmctld grants its allocation (a
    # message to srun, once slurmd has registered), so this waits on Slurm's own event.
    if ! timeout 60 srun --quiet --nodes=1 --time=1 true; then
        echo "slurm: no job ran on the node within 60 s:" >&2
        sinfo >&2 || true
        tail -n 20 "$SLURM_DIR"/log/*.log "$SLURM_DIR"/log/*.out >&2 || true
        return 1
    fi
    echo "slurm: $(sinfo -V) up: node $host ($(sinfo -h -o '%c CPUs')), config $SLURM_CONF"
}

slurm_stop() {
    [ -n "${SLURM_CONF:-}" ] && scancel --quiet --user="$(id -un)" 2>/dev/null || true
    local pid
    for pid in ${SLURMD_PID:-} ${SLURM_CTLD_PID:-}; do
        kill "$pid" 2>/dev/null && wait "$pid" 2>/dev/null || true
    done
    if [ -n "${SLURM_MUNGE:-}" ]; then
        if [ -f "$SLURM_MUNGE/munged.pid" ]; then
            pid=$(cat "$SLURM_MUNGE/munged.pid")
            # munged is a daemon, not our child (where no init reaps it, it stays a zombie): wait
            # for its last log line, written after its seed file, before the folder goes.
            kill "$pid" 2>/dev/null && slurm_wait_line "$SLURM_MUNGE/munged.log" 'Stopping munge' 10 || true
        fi
        rm -rf "$SLURM_MUNGE" || true
    fi
    SLURMD_PID="" SLURM_CTLD_PID="" SLURM_MUNGE=""
}
