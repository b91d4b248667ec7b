#!/bin/bash
# Time from a fresh clone to the first evaluated example agent, following only the README.
set -e
# Run: bench/fresh_clone.sh [WORKDIR] (default /tmp/fresh-clone); prints each step's seconds.
W=${1:-/tmp/fresh-clone}; SRC=$(cd "$(dirname "$0")/.." && pwd); BRANCH=$(git -C "$SRC" rev-parse --abbrev-ref HEAD)
mkdir -p "$W" && cd "$W" && rm -rf clone
t0=$(date +%s.%N)
git clone -q --branch "$BRANCH" "$SRC" clone
cd clone
t1=$(date +%s.%N)
make setup
t2=$(date +%s.%N)
source .venv/bin/activate
shopvrb2 generate --scenes 60 --out data/small --no-sequences
t3=$(date +%s.%N)
shopvrb2 evaluate examples/state_agent.py --data data/small --split train -n 20
t4=$(date +%s.%N)
echo "clone $(echo "$t1-$t0" | bc) s; make setup $(echo "$t2-$t1" | bc) s; generate $(echo "$t3-$t2" | bc) s; evaluate $(echo "$t4-$t3" | bc) s; total $(echo "$t4-$t0" | bc) s"
uptime
