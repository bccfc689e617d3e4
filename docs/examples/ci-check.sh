#!/usr/bin/env bash
# A CI job that checks one scenario against a limit, with a slidewave server
# of its own on localhost (docs/python-client.md, "In a CI pipeline"):
#   docs/examples/ci-check.sh CASE.json MAX_ELEVATION
# Exit 0: the wave stays at or below MAX_ELEVATION (m a.s.l.) on the case's
# first run-up probe; 1: it reaches above it, or the job did not succeed;
# 2-7: slidewave's exit codes (2 a case the server refuses, 3 no server).
# SLIDEWAVE_SERVER_BIN and SLIDEWAVE_PYTHON name the server and the Python
# with the client (default: this repository's build/ and .venv/).
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 CASE.json MAX_ELEVATION" >&2; exit 2; }
case_file=$1 limit=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
server=${SLIDEWAVE_SERVER_BIN:-$root/build/server/slidewave-server}
py=${SLIDEWAVE_PYTHON:-$root/.venv/bin/python}
data=$(mktemp -d)
# Port 0: the server takes a free port and prints it on its first line.
"$server" --listen 127.0.0.1:0 --metrics off --data "$data/server" > "$data/server.log" 2>&1 &
pid=$!
# SIGTERM drains the server (running jobs checkpoint); then the data goes.
trap 'kill -TERM "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$data"' EXIT
for _ in $(seq 100); do grep -q "listening on" "$data/server.log" && break; sleep 0.1; done
SLIDEWAVE_SERVER=$(sed -n 's/^slidewave-server: listening on \([^,]*\),.*/\1/p' "$data/server.log")
export SLIDEWAVE_SERVER
"$py" -m slidewave info --wait 30 > /dev/null  # exit 3 if it never answers
# JSON lines: the state changes, then the finished job.
"$py" -m slidewave run "$case_file" --json --quiet > "$data/run.jsonl"
"$py" - "$data/run.jsonl" "$limit" <<'PY'
import json
import sys

job = json.loads(open(sys.argv[1]).read().splitlines()[-1])["job"]
limit = float(sys.argv[2])
s = job["summary"]
if not s["max_runup"] or s["max_runup"][0] is None:
    print(f"job {job['id']}: the run-up bank stayed dry: at or below {limit:g} m")
    sys.exit(0)
# The elevation reached: the probe's still-water level plus its run-up.
reached = s["runup_still_water_level"][0] + s["max_runup"][0]
verdict = "at or below" if reached <= limit else "ABOVE"
print(f"job {job['id']}: the wave reaches {reached:.2f} m a.s.l. at t = "
      f"{s['max_runup_time'][0]:.1f} s on {s['runup_names'][0]}: {verdict} {limit:g} m")
sys.exit(0 if reached <= limit else 1)
PY
