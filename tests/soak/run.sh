#!/usr/bin/env bash
# The real-time loop for an hour (not part of .ci/run): `trislide drive` at 1 kHz fed by
# feed.py's mixed stream (driving, pauses, bursts, garbage), its memory (RSS) sampled every
# 10 s, then its summary (deadline misses, the period's median/p99/p99.9/max) and check.py
# over every set-point in the log.
#
# Usage: tests/soak/run.sh [SECONDS] (3600 by default), from the repository's root, after
# `cargo build --release`; DRIVE_ARGS adds options to `drive` (for example
# DRIVE_ARGS="--realtime 80 --cpu 1"). Writes target/soak/{drive.json,feed.json,rss.txt,check.json};
# the log (about 1 GB an hour) is deleted once checked.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-3600}
out=target/soak
mkdir -p "$out"
bin=target/release/trislide
port=$(python3 -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$bin" describe --json > "$out/describe.json"
"$bin" drive --rate 1000 --listen "127.0.0.1:$port" --send 127.0.0.1:9 --duration "$seconds" \
    --log "$out/drive.csv" --json ${DRIVE_ARGS:-} > "$out/drive.json" 2> "$out/drive.err" &
drive=$!
sleep 1
python3 tests/soak/feed.py "127.0.0.1:$port" "$seconds" > "$out/feed.json" &
feed=$!
: > "$out/rss.txt"
while kill -0 "$drive" 2>/dev/null; do
    awk -v t="$SECONDS" '/VmRSS/ {print t, $2}' "/proc/$drive/status" >> "$out/rss.txt" 2>/dev/null || true
    sleep 10
done
wait "$drive"
wait "$feed" || true
status=0
python3 tests/soak/check.py "$out/drive.csv" "$out/describe.json" 1000 > "$out/check.json" || status=1
rm -f "$out/drive.csv"
echo "drive: $(cat "$out/drive.json" | tr -d '\n ')"
echo "feed: $(cat "$out/feed.json")"
echo "check: $(cat "$out/check.json")"
echo "RSS (s kB): first $(head -2 "$out/rss.txt" | tail -1), last $(tail -1 "$out/rss.txt")"
exit "$status"
