#!/usr/bin/env bash
# A two-node Ray cluster on this machine, on the loopback interface: a head node and a
# worker node with one CPU each, dashboard (job server) on http://127.0.0.1:8265.
#
#   cluster/local.sh up       start both nodes (fails if this cluster is already up)
#   cluster/local.sh status   the nodes and resources (ray status)
#   cluster/local.sh down     stop both nodes: only this cluster's processes, never another Ray on the machine
#   cluster/local.sh kill-worker   SIGKILL the worker node (its raylet and all it started), as a preempted VM
#   cluster/local.sh add-worker    start a worker node again after kill-worker, as an autoscaler replaces one
#
# Each node has its own temp dir: on one machine, a shared one lets the worker's runtime-env
# agent delete the job's working directory under the driver.
# Every process of the cluster runs in a session (setsid) of its own whose id is kept in
# $SOC_RLLIB_CLUSTER_DIR/session (one line per session: the nodes of `up`, then one per
# `add-worker`), so that `down` stops exactly those processes.
# Settings: SOC_RLLIB_CLUSTER_DIR (default /tmp/soc_rllib_cluster), SOC_RLLIB_GCS_PORT (6380),
# SOC_RLLIB_DASHBOARD_PORT (8265), SOC_RLLIB_AGENT_PORT (52401, and the next one),
# SOC_RLLIB_CLIENT_PORT (6381); RAY (the ray executable; default: the repository's .venv);
# RAY_AUTH_MODE / RAY_AUTH_TOKEN / RAY_AUTH_TOKEN_PATH as Ray reads them (token authentication by default).
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
STATE_DIR="${SOC_RLLIB_CLUSTER_DIR:-/tmp/soc_rllib_cluster}"
GCS_PORT="${SOC_RLLIB_GCS_PORT:-6380}"
DASHBOARD_PORT="${SOC_RLLIB_DASHBOARD_PORT:-8265}"
# Ray's fixed default ports (agent 52365, client 10001) would collide with any other Ray
# on the machine, and the two nodes' agents with each other: give each its own.
AGENT_PORT="${SOC_RLLIB_AGENT_PORT:-52401}"  # head's; the worker's is the next one
CLIENT_PORT="${SOC_RLLIB_CLIENT_PORT:-6381}"  # below Ray's worker port range
RAY="${RAY:-$REPO/.venv/bin/ray}"
[ -x "$RAY" ] || RAY="$(command -v ray)"
SESSION_FILE="$STATE_DIR/session"
# Job entrypoints (soc-rllib) resolve on the PATH the nodes were started with.
export PATH="$(dirname "$RAY"):$PATH"

session_alive() {
    [ -f "$SESSION_FILE" ] && [ -n "$(session_pids)" ]
}

session_ids() {
    # The cluster's sessions, comma-separated (as pkill -s takes them).
    paste -s -d, "$SESSION_FILE"
}

session_pids() {
    # Zombies (state Z) have exited already; they only wait to be reaped.
    ps -e -o pid=,sid=,stat= | awk -v sids="$(session_ids)" \
        'BEGIN { split(sids, list, ","); for (i in list) wanted[list[i]] = 1 } ($2 in wanted) && $3 !~ /^Z/ { print $1 }'
}

node_count() {
    "$RAY" status --address="127.0.0.1:$GCS_PORT" 2> /dev/null | grep -c " node_" || true
}

start_worker() {
    # A worker node of one CPU in a new session, its id appended to the session file. On a loaded machine
    # `ray start` gives up after 30 s of waiting for the raylet to register, while the raylet goes on and
    # registers later: then wait for the node to appear instead of failing.
    local nodes_before
    nodes_before="$(node_count)"
    start_worker_session && return 0
    for _ in $(seq 1 60); do
        [ "$(node_count)" -gt "$nodes_before" ] && return 0
        sleep 2
    done
    return 1
}

start_worker_session() {
    setsid bash -c '
        set -e
        echo $$ >> "$0"
        "$1" start --address="127.0.0.1:$2" --node-ip-address=127.0.0.1 --num-cpus=1 \
            --dashboard-agent-listen-port="$(($4 + 1))" --temp-dir="$3/ray-worker" \
            --disable-usage-stats >> "$3/worker.log" 2>&1
    ' "$SESSION_FILE" "$RAY" "$GCS_PORT" "$STATE_DIR" "$AGENT_PORT" < /dev/null
}

up() {
    if session_alive; then
        echo "local cluster already up (sessions $(session_ids)); run: $0 down" >&2
        exit 1
    fi
    mkdir -p "$STATE_DIR"
    # Ray starts nodes with token authentication unless RAY_AUTH_MODE=disabled, and `ray start` wants
    # the token to exist already: make ~/.ray/auth_token if no token is set (RAY_AUTH_TOKEN,
    # RAY_AUTH_TOKEN_PATH or that file). Both nodes, and every driver and `ray job submit` on this
    # machine, then find the same one.
    if [ "${RAY_AUTH_MODE:-token}" != disabled ]; then
        "$RAY" get-auth-token --generate > /dev/null
    fi
    # setsid: the nodes and everything they spawn share a new session, whatever this shell is.
    setsid bash -c '
        set -e
        echo $$ > "$0"
        "$1" start --head --node-ip-address=127.0.0.1 --port="$2" --num-cpus=1 \
            --include-dashboard=true --dashboard-host=127.0.0.1 --dashboard-port="$3" \
            --dashboard-agent-listen-port="$5" --ray-client-server-port="$6" \
            --temp-dir="$4/ray" --disable-usage-stats > "$4/head.log" 2>&1
    ' "$SESSION_FILE" "$RAY" "$GCS_PORT" "$DASHBOARD_PORT" "$STATE_DIR" "$AGENT_PORT" "$CLIENT_PORT" < /dev/null &&
        start_worker || {
        echo "failed to start the local cluster; logs in $STATE_DIR/head.log and worker.log" >&2
        down
        exit 1
    }
    # The job server answers before the head's agent can run jobs: wait for a trivial job.
    for attempt in $(seq 1 30); do
        if "$RAY" job submit --address="http://127.0.0.1:$DASHBOARD_PORT" -- true > /dev/null 2>&1; then
            break
        fi
        if [ "$attempt" = 30 ]; then
            echo "the job server at http://127.0.0.1:$DASHBOARD_PORT does not accept jobs; see $STATE_DIR" >&2
            down
            exit 1
        fi
        sleep 2
    done
    echo "local cluster up: GCS 127.0.0.1:$GCS_PORT, jobs at http://127.0.0.1:$DASHBOARD_PORT (sessions $(session_ids))"
}

status() {
    if ! session_alive; then
        echo "local cluster down"
        exit 3
    fi
    "$RAY" status --address="127.0.0.1:$GCS_PORT"
}

down() {
    if ! session_alive; then
        rm -f "$SESSION_FILE"
        echo "local cluster down"
        return 0
    fi
    pkill -TERM -s "$(session_ids)" || true
    for _ in $(seq 1 50); do
        [ -z "$(session_pids)" ] && break
        sleep 0.2
    done
    # A process may be spawned while the others stop, and a killed one takes a moment to
    # exit: kill until the session is empty.
    for _ in $(seq 1 50); do
        [ -z "$(session_pids)" ] && break
        pkill -KILL -s "$(session_ids)" 2>/dev/null || true
        sleep 0.2
    done
    if [ -n "$(session_pids)" ]; then
        echo "processes of the local cluster survived SIGKILL: $(session_pids | tr '\n' ' ')" >&2
        exit 1
    fi
    rm -f "$SESSION_FILE"
    echo "local cluster down"
}

kill_worker() {
    if ! session_alive; then
        echo "local cluster down" >&2
        exit 3
    fi
    # The worker node's own processes name its temp dir; the workers and agents are its raylet's children.
    local pids frontier
    pids="$(ps -e -o pid=,args= | awk -v dir="$STATE_DIR/ray-worker/" 'index($0, dir) { print $1 }' |
        grep -x -F -f <(session_pids) || true)"
    if [ -z "$pids" ]; then
        echo "no worker node is running" >&2
        exit 1
    fi
    frontier="$pids"
    while [ -n "$frontier" ]; do
        frontier="$(for pid in $frontier; do pgrep -P "$pid" || true; done)"
        pids="$pids $frontier"
    done
    # shellcheck disable=SC2086  # one pid per word
    kill -KILL $pids 2> /dev/null || true
    echo "worker node killed: $(echo $pids | wc -w) processes"
}

add_worker() {
    if ! session_alive; then
        echo "local cluster down" >&2
        exit 3
    fi
    start_worker
    echo "worker node added (session $(tail -n 1 "$SESSION_FILE"))"
}

case "${1:-}" in
    up) up ;;
    down) down ;;
    status) status ;;
    kill-worker) kill_worker ;;
    add-worker) add_worker ;;
    *)
        echo "usage: $0 up|down|status|kill-worker|add-worker" >&2
        exit 2
        ;;
esac
