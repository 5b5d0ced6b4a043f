#!/usr/bin/env bash
# Long pipeline profiles (`paper`) in the background, resumable across sessions and machines:
#   scripts/background-jobs.sh start PROFILE JOBS STUDY...
#       build the release binary, freeze it with pipeline.toml and scenes/ (so that edits
#       of the work tree do not reach running cases), bring the stored entries of
#       results/ into the cache (`--store results`: partial ones resume from their
#       checkpoints), queue the profile's missing cases study by study in the order given
#       (the cases of a study in pipeline.toml's order) and start JOBS jobs that share the
#       queue, one thread a case. Refuses while jobs of an earlier start still run.
#   scripts/background-jobs.sh queue PROFILE STUDY...
#       print the queue `start` would run (missing cases, `study/case` a line); no job.
#   scripts/background-jobs.sh status
#       the jobs' process ids and the last lines of their logs.
#   scripts/background-jobs.sh stop
#       stop the jobs (SIGTERM to each job's process group: a running case writes its
#       checkpoint and resumes from it at the next start).
#   scripts/background-jobs.sh archive PROFILE
#       copy the profile's cache entries (complete and partial) into results/; commit it.
# A job takes a case by creating its claim directory (mkdir is atomic), so two jobs never
# run the same case; `start` clears the claims first. The cache is $RBCFLOW_CACHE (default
# $HOME/.cache/rbcflow), the jobs' state $RBCFLOW_JOBS (default $HOME/.cache/rbcflow-jobs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd)
export RBCFLOW_CACHE="${RBCFLOW_CACHE:-$HOME/.cache/rbcflow}"
STATE="${RBCFLOW_JOBS:-$HOME/.cache/rbcflow-jobs}"
BIN="$STATE/rbcflow"
FROZEN="$STATE/frozen"

usage() {
    sed -n '2,21p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

running_jobs() {
    local f
    for f in "$STATE"/job-*.pid; do
        [ -e "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null && echo "$(basename "$f" .pid) $(cat "$f")"
    done
    return 0
}

# The missing cases of each study, in the order given: the case array of the Slurm
# script `rbcflow submit --dry-run` would write (one `study/case  # seconds` a line).
queue() {
    local binary=$1 pipeline=$2 profile=$3
    shift 3
    local study
    for study in "$@"; do
        "$binary" submit --profile "$profile" --pipeline "$pipeline" --study "$study" \
            --store "$ROOT/results" --dry-run |
            awk '/^cases=\($/ {on = 1; next} on && /^\)$/ {on = 0} on {print $1}'
    done
}

job() {
    local list=$1 profile=$2 id claim
    while read -r id; do
        [ -z "$id" ] && continue
        claim="$STATE/claims/${id//\//_}"
        mkdir "$claim" 2>/dev/null || continue
        echo "$(date -u +%FT%TZ) start $id"
        local rc=0
        "$BIN" case "$id" --profile "$profile" --pipeline "$FROZEN/pipeline.toml" \
            --threads 1 >"$claim/log" 2>&1 || rc=$?
        tail -n 3 "$claim/log"
        echo "$(date -u +%FT%TZ) end $id rc=$rc"
    done <"$list"
}

cmd="${1:-}"
[ $# -gt 0 ] && shift
case "$cmd" in
start)
    [ $# -ge 3 ] || usage
    profile=$1 jobs=$2
    shift 2
    [[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "JOBS must be a positive integer, got '$jobs'" >&2; exit 2; }
    if [ -n "$(running_jobs)" ]; then
        echo "jobs of an earlier start still run ($STATE):" >&2
        running_jobs >&2
        exit 1
    fi
    mkdir -p "$STATE"
    cargo build --release --quiet
    cp target/release/rbcflow "$BIN"
    rm -rf "$FROZEN" "$STATE/claims"
    mkdir -p "$FROZEN" "$STATE/claims"
    cp -r pipeline.toml scenes "$FROZEN/"
    queue "$BIN" "$FROZEN/pipeline.toml" "$profile" "$@" >"$STATE/queue.txt"
    echo "$(wc -l <"$STATE/queue.txt") case(s) queued in $STATE/queue.txt"
    for j in $(seq 1 "$jobs"); do
        # `job` runs in a detached shell of its own (setsid): the session may end.
        RBCFLOW_JOBS="$STATE" setsid nohup nice -n 5 "$ROOT/scripts/background-jobs.sh" _job "$STATE/queue.txt" "$profile" \
            >>"$STATE/job-$j.log" 2>&1 </dev/null &
        echo $! >"$STATE/job-$j.pid"
        sleep 1
    done
    running_jobs
    ;;
queue)
    [ $# -ge 2 ] || usage
    profile=$1
    shift
    cargo build --release --quiet
    queue "$ROOT/target/release/rbcflow" "$ROOT/pipeline.toml" "$profile" "$@"
    ;;
status)
    running_jobs
    for f in "$STATE"/job-*.log; do
        [ -e "$f" ] && { echo "== $f"; tail -n 4 "$f"; }
    done
    ;;
stop)
    running_jobs | while read -r name pid; do
        echo "stopping $name ($pid)"
        kill -TERM -- "-$pid" 2>/dev/null || true
    done
    ;;
archive)
    [ $# -eq 1 ] || usage
    cargo build --release --quiet
    target/release/rbcflow archive --profile "$1" --to results
    ;;
_job)
    job "$@"
    ;;
*)
    usage
    ;;
esac
