#!/usr/bin/env bash
# The Slurm job array of docs/sharding.md, run for real on a one-node Slurm cluster that this
# script builds in a temporary folder and tears down again (also on failure).
#
# Run as root on Debian: bash tests/slurm/run.sh
# What it does, checks and leaves behind: docs/sharding.md, "Tested on a real Slurm".
set -uo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
DOC=$REPO/docs/sharding.md
SECTION='## Slurm job array'
SHARDS_PLAIN=4            # the plain case: 4 shards (array tasks, N) of a 40-pair dataset
PAIRS_PLAIN=40
SHARDS_REQUEUE=2          # the requeue case: 2 shards of 800 pairs, long enough (seconds) to be
PAIRS_REQUEUE=1600        # caught mid-run, with half the files 4 such shards would write
WIDTH=64
HEIGHT=48
SAMPLE=5
REQUEUE_TASK=1
# Ports of this private cluster, away from Slurm's defaults (6817/6818) so a real cluster on the
# machine is not disturbed.
CTLD_PORT=16817
SLURMD_PORT=16818

passed=0
failed=0
finished=
T=
CTLD_PID=
SLURMD_PID=
MUNGED_PID=
SNAPSHOT=

say() { printf '%s\n' "$*"; }
pass() {
    passed=$((passed + 1))
    say "ok $passed - $*"
}
# A failed check ends the run: later checks depend on it. The EXIT trap cleans up and reports.
fail() {
    failed=$((failed + 1))
    say "FAILED: $*" >&2
    exit 1
}
# The last lines of a log, indented, for a failure message.
tail_of() { [ -f "$1" ] && tail -n "${2:-15}" "$1" | sed 's/^/    /' >&2; }

# True while process $1 exists and is not a zombie (our own children stay zombies until waited).
alive() {
    local state
    state=$(ps -o stat= -p "$1" 2>/dev/null) || return 1
    [[ $state != Z* ]]
}

# Wait up to $1 seconds for process $2 to end.
wait_gone() {
    local deadline=$((SECONDS + $1))
    while alive "$2"; do
        [ $SECONDS -ge $deadline ] && return 1
        sleep 0.2
    done
}

# Stop process $1: SIGTERM, then SIGKILL if it is still there after $2 seconds.
stop_pid() {
    [ -n "$1" ] || return 0
    alive "$1" || return 0
    kill -TERM "$1" 2>/dev/null
    wait_gone "$2" "$1" || kill -KILL "$1" 2>/dev/null
    wait_gone 5 "$1"
}

# Stop the daemon named $1 whose pid file is $2 (the same process as the one we started, unless
# it forked anyway). The pid is trusted only while it is still that daemon.
stop_pidfile() {
    local pid
    pid=$(cat "$2" 2>/dev/null) || return 0
    [ -n "$pid" ] && [ "$(ps -o comm= -p "$pid" 2>/dev/null)" = "$1" ] && stop_pid "$pid" 10
    return 0
}

# Processes that carry this run's marker variable: slurmctld, slurmd and every slurmstepd they
# start inherit it from us, the jobs from the submitting shell. They are ours and only ours.
marked_pids() {
    local environ pid
    for environ in /proc/[0-9]*/environ; do
        pid=${environ#/proc/}
        pid=${pid%/environ}
        [ "$pid" = $$ ] && continue
        if { tr '\0' '\n' <"$environ"; } 2>/dev/null | grep -qxF "PARALLAX_SLURM_RUN=$T"; then
            echo "$pid"
        fi
    done
}

# Files Slurm and MUNGE would write by default, and the checkout: all must be the same after the
# run as before it.
watched_state() {
    local dirs=() d
    shopt -s nullglob
    for d in /etc/slurm /etc/munge /var/lib/munge /var/log/munge /run/munge \
        /var/lib/slurm* /var/log/slurm* /var/spool/slurm* /run/slurm*; do
        [ -e "$d" ] && dirs+=("$d")
    done
    shopt -u nullglob
    [ ${#dirs[@]} -gt 0 ] && find "${dirs[@]}" -printf '%p %s %T@ %u\n' | sort
    git -C "$REPO" status --porcelain --ignored 2>/dev/null
}

cleanup() {
    [ -n "$T" ] || return 0
    if [ -n "$CTLD_PID" ] && alive "$CTLD_PID"; then
        # Jobs first (their processes are slurmstepd's, which outlive slurmd), then the daemons.
        local jobs deadline=$((SECONDS + 40))
        mapfile -t jobs < <(squeue -h -o %A 2>/dev/null | sort -u)
        [ ${#jobs[@]} -gt 0 ] && scancel "${jobs[@]}" 2>/dev/null
        while [ -n "$(squeue -h -o %A 2>/dev/null)" ] && [ $SECONDS -lt $deadline ]; do
            sleep 0.5
        done
        scontrol shutdown >/dev/null 2>&1
    fi
    stop_pid "$SLURMD_PID" 20
    stop_pid "$CTLD_PID" 20
    local pid
    stop_pidfile slurmd "$T/run/slurmd.pid"
    stop_pidfile slurmctld "$T/run/slurmctld.pid"
    for pid in $(marked_pids); do
        [ "$pid" = "$MUNGED_PID" ] || stop_pid "$pid" 5
    done
    stop_pid "$MUNGED_PID" 10
    stop_pidfile munged "$T/munge/munged.pid"
    # Reap our children so no zombie is left for pgrep to see.
    wait 2>/dev/null
}

on_exit() {
    local rc=$? cleanup_start=$SECONDS
    trap - EXIT
    cleanup
    [ -n "$MUNGED_PID" ] && say "stopping jobs and daemons: $((SECONDS - cleanup_start)) s"
    if [ -n "$MUNGED_PID" ]; then
        # The run started daemons: check that they and everything they wrote outside $T are gone.
        # An exited slurmstepd is a child of pid 1 (it detached from slurmd) and shows as a
        # zombie until pid 1 reaps it; give that a moment, and count only processes that run.
        local left zombies deadline=$((SECONDS + 15))
        while [ -n "$(pgrep 'slurm|munge')" ] && [ $SECONDS -lt $deadline ]; do sleep 0.5; done
        left=$(ps -eo pid=,stat=,comm= | awk '$2 !~ /^Z/ && $3 ~ /slurm|munge/')
        zombies=$(ps -eo pid=,stat=,comm= | awk '$2 ~ /^Z/ && $3 ~ /slurm|munge/' | wc -l)
        if [ -n "$left" ]; then
            failed=$((failed + 1))
            say "FAILED: processes left running after cleanup:" >&2
            say "$left" >&2
        elif [ "$zombies" -gt 0 ]; then
            pass "no slurm or munge process left running ($zombies exited, not yet reaped by pid 1)"
        else
            pass "no slurm or munge process left (pgrep)"
        fi
        if [ -n "$SNAPSHOT" ]; then
            if diff <(printf '%s\n' "$SNAPSHOT") <(watched_state) >"$T/leftovers.diff"; then
                pass "nothing written outside the temporary folder (Slurm/MUNGE system folders, checkout)"
            else
                failed=$((failed + 1))
                say "FAILED: files changed outside the temporary folder:" >&2
                tail_of "$T/leftovers.diff" 30
            fi
        fi
    fi
    if [ -z "$finished" ] && [ $failed -eq 0 ]; then
        failed=1
        say "FAILED: stopped early (exit code $rc)" >&2
    fi
    if [ $failed -eq 0 ] && [ -z "${PARALLAX_SLURM_KEEP:-}" ]; then
        local rm_start=$SECONDS
        [ -n "$T" ] && rm -rf "$T"
        say "removing $T: $((SECONDS - rm_start)) s"
    elif [ -n "$T" ]; then
        say "files kept in $T (daemons: $T/log, jobs: $T/log/parallax-*.out)" >&2
    fi
    say "total: $SECONDS s"
    say "slurm: $passed passed, $failed failed"
    [ $failed -eq 0 ] || exit 1
    exit 0
}
trap on_exit EXIT
trap 'exit 130' INT TERM HUP

# --- preconditions -------------------------------------------------------------------------
[ "$(id -u)" = 0 ] || fail "not root: this test installs packages and starts Slurm daemons (run it as root)"
command -v apt-get >/dev/null && command -v dpkg >/dev/null ||
    fail "no apt-get/dpkg: this test installs Debian's slurm-wlm and munge packages"
[ -f "$DOC" ] || fail "cannot find $DOC"

T=$(mktemp -d -t parallax-slurm.XXXXXX) || fail "mktemp -d failed"
chmod 755 "$T" # the munge user must reach its folder inside
mkdir -p "$T/log" "$T/run" "$T/state" "$T/spool" "$T/work" "$T/data"
say "temporary folder: $T"

# --- packages and the binary ---------------------------------------------------------------
missing=()
for package in slurm-wlm munge; do
    dpkg -s "$package" >/dev/null 2>&1 || missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing ${missing[*]}"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"; } \
        >"$T/log/apt.log" 2>&1 || { tail_of "$T/log/apt.log"; fail "apt-get install ${missing[*]} failed"; }
fi
for tool in munged munge unmunge slurmctld slurmd sbatch squeue scontrol sinfo scancel setpriv; do
    command -v "$tool" >/dev/null || fail "$tool not found after installing slurm-wlm and munge"
done
pass "slurm-wlm $(dpkg-query -W -f='${Version}' slurm-wlm) and munge $(dpkg-query -W -f='${Version}' munge) installed"

running=$(pgrep -a 'slurm|munge')
[ -z "$running" ] || fail "a Slurm or MUNGE process is already running (stop it first, e.g. systemctl stop slurmd slurmctld munge): $running"

start=$SECONDS
(cd "$REPO" && cargo build --release --locked --bin parallax) >"$T/log/build.log" 2>&1 ||
    { tail_of "$T/log/build.log"; fail "cargo build --release failed"; }
BIN_DIR=${CARGO_TARGET_DIR:-$REPO/target}/release
[ -x "$BIN_DIR/parallax" ] || fail "no parallax binary in $BIN_DIR after cargo build --release"
export PATH="$BIN_DIR:$PATH"
export NODEVICE_SELECT=1
pass "parallax built (cargo build --release, $((SECONDS - start)) s), $BIN_DIR on PATH for the jobs"

SNAPSHOT=$(watched_state)

# --- the doc's two blocks -------------------------------------------------------------------
# Block $1 (1-based) of the fenced bash blocks in the doc's Slurm section.
doc_block() {
    awk -v want="$1" -v section="$SECTION" '
        /^## / { insec = ($0 == section); next }
        insec && /^```bash$/ { n++; inblk = (n == want); next }
        insec && /^```$/ { inblk = 0; next }
        inblk { print }
    ' "$DOC"
}
blocks=$(awk -v section="$SECTION" '/^## / { insec = ($0 == section) } insec && /^```bash$/ { n++ } END { print n + 0 }' "$DOC")
[ "$blocks" = 2 ] || fail "expected 2 bash blocks (job script, submit) under '$SECTION' in docs/sharding.md, found $blocks"
doc_block 1 >"$T/work/parallax-gen.sh"
doc_block 2 >"$T/work/submit.sh"
grep -q '^#SBATCH --array=' "$T/work/parallax-gen.sh" || fail "the doc's first block is no job array script (no #SBATCH --array)"
grep -q -- '--resume' "$T/work/parallax-gen.sh" || fail "the doc's job script does not pass --resume"
grep -q -- '--dependency=afterok:' "$T/work/submit.sh" || fail "the doc's merge is not submitted with --dependency=afterok"
grep -q 'sbatch --parsable .*parallax-gen.sh' "$T/work/submit.sh" || fail "the doc's submit block does not submit parallax-gen.sh"
scene=$(grep -o 'parallax generate [^ ]*' "$T/work/parallax-gen.sh" | awk '{ print $3 }')
[ -n "$scene" ] && [ -f "$REPO/$scene" ] ||
    fail "the doc's job script renders '$scene', which is not a file of the repository"
# The jobs run in the submit folder: give it the checkout's scenes/ so the doc's path resolves.
ln -s "$REPO/scenes" "$T/work/scenes"
pass "job script and submit commands cut out of docs/sharding.md; its scene $scene exists"

# --- MUNGE and Slurm ------------------------------------------------------------------------
start=$SECONDS
SOCKET=$T/munge/munge.socket.2
mkdir -m 755 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 600 "$T/munge/munge.key"
chown -R munge:munge "$T/munge"
setpriv --reuid=munge --regid=munge --init-groups \
    env PARALLAX_SLURM_RUN="$T" munged --foreground --key-file="$T/munge/munge.key" --socket="$SOCKET" \
    --log-file="$T/munge/munged.log" --pid-file="$T/munge/munged.pid" \
    --seed-file="$T/munge/munged.seed" >"$T/log/munged.out" 2>&1 &
MUNGED_PID=$!
deadline=$((SECONDS + 20))
until munge -n -S "$SOCKET" 2>/dev/null | unmunge -S "$SOCKET" >/dev/null 2>&1; do
    alive "$MUNGED_PID" || { tail_of "$T/log/munged.out"; fail "munged stopped"; }
    [ $SECONDS -lt $deadline ] || { tail_of "$T/log/munged.out"; fail "munged did not answer on $SOCKET within 20 s"; }
    sleep 0.2
done
[ "$(ps -o user= -p "$MUNGED_PID" | tr -d ' ')" = munge ] || fail "munged does not run as user munge"
pass "munged runs as user munge, socket $SOCKET, a credential round-trips"

HOST=$(hostname -s)
export SLURM_CONF=$T/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=parallaxtest
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire is also how long a requeued job waits before it starts again (default 120 s).
AuthInfo=socket=$SOCKET,cred_expire=10
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/run/slurmctld.pid
SlurmdPidFile=$T/run/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
JobRequeue=1
MinJobAge=900
MailProg=/bin/true
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
env PARALLAX_SLURM_RUN="$T" slurmctld -D -f "$SLURM_CONF" >"$T/log/slurmctld.out" 2>&1 &
CTLD_PID=$!
env PARALLAX_SLURM_RUN="$T" slurmd -D -f "$SLURM_CONF" >"$T/log/slurmd.out" 2>&1 &
SLURMD_PID=$!
deadline=$((SECONDS + 60))
until [ "$(sinfo -h -n "$HOST" -o %T 2>/dev/null)" = idle ]; do
    alive "$CTLD_PID" || { tail_of "$T/log/slurmctld.out"; fail "slurmctld stopped"; }
    alive "$SLURMD_PID" || { tail_of "$T/log/slurmd.out"; fail "slurmd stopped"; }
    [ $SECONDS -lt $deadline ] || { sinfo >&2; tail_of "$T/log/slurmctld.log"; fail "node $HOST not idle within 60 s"; }
    sleep 0.5
done
pass "slurmctld and slurmd up, node $HOST idle ($(sinfo -h -o '%P %c CPUs'), $((SECONDS - start)) s)"

# --- helpers for the two cases ---------------------------------------------------------------
# Field $2 of job $1 in `scontrol show job` (first occurrence).
job_field() { scontrol -o show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }

# The environment of one case: the doc's variables with the test's small sizes.
case_env() { # data dir, pairs
    export DATA=$1 PAIRS=$2 N=$SHARDS WIDTH=$WIDTH HEIGHT=$HEIGHT
    export SAMPLE=$SAMPLE SBATCH_OUTPUT="$T/log/%x-%j.out" PARALLAX_SLURM_RUN=$T
}

# Submit the doc's block 2 (array + merge) from the work folder; sets ARRAY_ID and MERGE_ID.
submit_case() { # name, data dir, pairs
    # A separate bash so that -e holds inside the doc's commands (a `||` would switch it off here).
    (cd "$T/work" && case_env "$2" "$3" &&
        exec bash -e -c 'source ./submit.sh; echo "array_job_id=$ARRAY_JOB_ID"') \
        >"$T/log/submit-$1.out" 2>&1 || { tail_of "$T/log/submit-$1.out"; fail "$1: the doc's submit commands failed"; }
    ARRAY_ID=$(sed -n 's/^array_job_id=\([0-9][0-9]*\)$/\1/p' "$T/log/submit-$1.out")
    MERGE_ID=$(sed -n 's/^Submitted batch job \([0-9][0-9]*\)$/\1/p' "$T/log/submit-$1.out")
    [ -n "$ARRAY_ID" ] && [ -n "$MERGE_ID" ] ||
        { tail_of "$T/log/submit-$1.out"; fail "$1: no array or merge job id in sbatch's output"; }
    [ "$(job_field "$MERGE_ID" Dependency)" != "(null)" ] ||
        fail "$1: merge job $MERGE_ID has no dependency"
    [ "$(scontrol -o show job "$MERGE_ID" | wc -l)" = 1 ] ||
        fail "$1: merge job $MERGE_ID is not one job (an array?)"
}

# Wait until the merge job has ended, then check it and every array task.
await_case() { # name, timeout in s
    local deadline=$((SECONDS + $2)) state reason
    while :; do
        state=$(job_field "$MERGE_ID" JobState)
        reason=$(job_field "$MERGE_ID" Reason)
        case $state in
        COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED) break ;;
        esac
        [ "$reason" = DependencyNeverSatisfied ] && break
        [ $SECONDS -lt $deadline ] || { squeue >&2; fail "$1: merge job $MERGE_ID not done within $2 s (state $state)"; }
        sleep 1
    done
    local tasks bad
    tasks=$(scontrol -o show job "$ARRAY_ID" | grep -c 'ArrayTaskId=')
    bad=$(scontrol -o show job "$ARRAY_ID" | grep -v 'JobState=COMPLETED .*ExitCode=0:0' |
        grep -o 'ArrayTaskId=[^ ]* JobState=[^ ]*')
    [ "$tasks" = "$SHARDS" ] && [ -z "$bad" ] ||
        { tail_of "$(ls -t "$T"/log/parallax-gen-*.out | head -n 1)"; fail "$1: array job $ARRAY_ID: $tasks tasks, not all COMPLETED with exit code 0: $bad"; }
    pass "$1: array job $ARRAY_ID, $SHARDS tasks COMPLETED, exit code 0"
    [ "$state" = COMPLETED ] && [ "$(job_field "$MERGE_ID" ExitCode)" = 0:0 ] ||
        { tail_of "$T/log/parallax-merge-$MERGE_ID.out"; fail "$1: merge job $MERGE_ID ended $state/$reason (merge + verify --sample $SAMPLE)"; }
    pass "$1: merge job $MERGE_ID (afterok:$ARRAY_ID) COMPLETED: merge and verify --sample $SAMPLE passed in Slurm"
}

# The doc's job script as one process: its own generate arguments without --shard and --resume.
single_process() { # name, data dir, pairs, out
    cat >"$T/work/single.sh" <<'EOF'
parallax() {
    local args=() seen=0
    while [ $# -gt 0 ]; do
        case $1 in
        --shard) shift; seen=$((seen + 1)) ;;
        --resume) seen=$((seen + 1)) ;;
        --out) shift; args+=(--out "$REF_OUT") ;;
        *) args+=("$1") ;;
        esac
        shift
    done
    [ $seen = 2 ] || { echo "the job script's generate has no --shard and --resume" >&2; return 1; }
    echo "single process: parallax ${args[*]}"
    command parallax "${args[@]}"
}
EOF
    cat "$T/work/parallax-gen.sh" >>"$T/work/single.sh"
    (cd "$T/work" && case_env "$2" "$3" && export REF_OUT=$4 SLURM_ARRAY_TASK_ID=0 &&
        unset PARALLAX_SLURM_RUN && bash "$T/work/single.sh") >"$T/log/single-$1.out" 2>&1 ||
        { tail_of "$T/log/single-$1.out"; fail "$1: single-process parallax generate failed"; }
}

# The merged folder must equal the single-process run file for file, and verify must pass.
compare_case() { # name, data dir, pairs
    single_process "$1" "$2" "$3" "$T/data/single-$1"
    local files
    files=$(find "$2/merged" -type f | wc -l)
    diff -r "$2/merged" "$T/data/single-$1" >"$T/log/diff-$1.txt" 2>&1 ||
        { tail_of "$T/log/diff-$1.txt"; fail "$1: merged folder differs from the single-process run"; }
    [ "$files" -gt $((3 * $3)) ] || fail "$1: merged folder has only $files files for $3 pairs"
    pass "$1: merged folder ($files files, $3 pairs) equals a single-process generate (diff -r)"
    (cd "$T/work" && parallax verify "$2/merged" --sample "$SAMPLE" --quiet) >"$T/log/verify-$1.out" 2>&1 ||
        { tail_of "$T/log/verify-$1.out"; fail "$1: parallax verify --sample $SAMPLE failed"; }
    pass "$1: parallax verify $2/merged --sample $SAMPLE passes"
}

# --- case 1: the array as the doc prints it ----------------------------------------------------
start=$SECONDS
SHARDS=$SHARDS_PLAIN
submit_case plain "$T/data/plain" "$PAIRS_PLAIN"
await_case plain 300
compare_case plain "$T/data/plain" "$PAIRS_PLAIN"
say "plain case: $((SECONDS - start)) s"

# --- case 2: one task requeued mid-run ---------------------------------------------------------
start=$SECONDS
SHARDS=$SHARDS_REQUEUE
submit_case requeue "$T/data/requeue" "$PAIRS_REQUEUE"
TASK=${ARRAY_ID}_$REQUEUE_TASK
SHARD=$T/data/requeue/shard-$REQUEUE_TASK
per_shard=$((PAIRS_REQUEUE / SHARDS))
# Only the file system is polled here (no scontrol call in the loop), so the task is caught within
# a few tens of milliseconds of its third pair even when a shard takes only a few seconds.
deadline=$((SECONDS + 300))
until [ ! -e "$SHARD/manifest.json" ] && [ -d "$SHARD/labels" ] &&
    [ "$(find "$SHARD/labels" -name '*.json' | wc -l)" -ge 3 ]; do
    [ -e "$SHARD/manifest.json" ] && fail "requeue: task $TASK finished before it could be requeued (make its shard bigger)"
    [ $SECONDS -lt $deadline ] || fail "requeue: task $TASK did not start writing pairs within 300 s"
    sleep 0.02
done
scontrol requeue "$TASK" || fail "requeue: scontrol requeue $TASK failed"
TASK_JOB_ID=$(job_field "$TASK" JobId)
# Wait until the task is back in the queue and none of its processes is left.
task_pids() {
    local p
    for p in $(marked_pids); do
        { tr '\0' '\n' <"/proc/$p/environ"; } 2>/dev/null | grep -qxF "SLURM_JOB_ID=$TASK_JOB_ID" && echo "$p"
    done
}
deadline=$((SECONDS + 60))
while [ "$(job_field "$TASK" JobState)" = RUNNING ] || [ "$(job_field "$TASK" JobState)" = COMPLETING ] ||
    [ -n "$(task_pids)" ]; do
    [ $SECONDS -lt $deadline ] || fail "requeue: task $TASK still running 60 s after scontrol requeue"
    sleep 0.2
done
# What the cut left: these pairs must survive the restart untouched.
find "$SHARD/labels" -name '*.json' -printf '%i %T@ %p\n' | sort -k3 >"$T/log/at-requeue.txt"
kept=$(wc -l <"$T/log/at-requeue.txt")
[ ! -e "$SHARD/manifest.json" ] && [ -e "$SHARD/.parallax-run.json" ] && [ "$kept" -lt "$per_shard" ] ||
    fail "requeue: task $TASK was not cut off mid-run (manifest written or run file gone)"
pass "requeue: task $TASK cut off mid-run by scontrol requeue ($kept of $per_shard pairs written, no manifest)"
await_case requeue 400
restarts=$(job_field "$TASK" Restarts)
[ "$restarts" = 1 ] || fail "requeue: task $TASK has Restarts=$restarts, expected 1"
pass "requeue: Slurm restarted task $TASK (Restarts=1 in scontrol show job)"
changed=$(while read -r inode mtime path; do
    [ "$(stat -c %i "$path" 2>/dev/null)" = "$inode" ] &&
        [ "$(find "$path" -printf '%T@')" = "$mtime" ] || echo "$path"
done <"$T/log/at-requeue.txt")
[ -z "$changed" ] || fail "requeue: pairs written before the requeue were rewritten, not resumed: $changed"
# The restarted task's own report (its output file starts afresh on a restart).
summary=$(grep -o '([0-9]* rendered, [0-9]* already complete)' "$T/log/parallax-gen-$TASK_JOB_ID.out" | tail -n 1)
rendered=$(sed -n 's/^(\([0-9]*\) rendered, \([0-9]*\) already complete)$/\1/p' <<<"$summary")
complete=$(sed -n 's/^(\([0-9]*\) rendered, \([0-9]*\) already complete)$/\2/p' <<<"$summary")
[ -n "$rendered" ] && [ "$complete" = "$kept" ] && [ $((rendered + complete)) = "$per_shard" ] ||
    { tail_of "$T/log/parallax-gen-$TASK_JOB_ID.out"; fail "requeue: the restarted task did not resume ('$summary')"; }
pass "requeue: the $kept pairs written before the cut were kept (same inode and mtime); the restart resumed $summary"
compare_case requeue "$T/data/requeue" "$PAIRS_REQUEUE"
say "requeue case: $((SECONDS - start)) s"

finished=1
