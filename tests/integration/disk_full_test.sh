#!/usr/bin/env bash
# A real full disk under a running server (SQLite store on an 16 MiB tmpfs):
# the WAL is checkpointed while the server runs (so the database file holds
# the data and the WAL stays small), a write on the full disk is
# RESOURCE_EXHAUSTED and changes nothing, DeleteDataset still frees space
# (its commit goes into the WAL's kept pages), a job submitted then runs, and
# a kill -9 + restart on the still-full disk starts and logs what it does.
# Needs root (mount -t tmpfs), as CI and the developers' machines have.
# Usage: disk_full_test.sh path/to/crirl path/to/crirl_server
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SERVER -- "$@"

mnt="$dir/mnt"
mkdir -p "$mnt"
if ! mount -t tmpfs -o size=16m crirl-disk-full-test "$mnt" 2>"$dir/mount.err"; then
  echo "FAIL mount: a tmpfs is needed for a real full disk: $(cat "$dir/mount.err")"
  echo "$passed passed, $((failed+1)) failed"; exit 1
fi
cleanup_mount() { umount -l "$mnt" 2>/dev/null; }
trap 'cleanup_mount' EXIT

check generate 0 "expert return" -- "$CRIRL" taxi generate --episodes 100 --seed 11 --out "$dir/t"
taxi=(--trajectories "$dir/t/trajectories.csv" --features "$dir/t/features.csv"
      --num-states 501 --num-actions 6 --absorbing-state 500)

start_server "$mnt/crirl.db" first
for i in $(seq 1 14); do
  check "run-$i" 0 "SUCCEEDED" -- "$CRIRL" run --server "$addr" --timeout 300 "${taxi[@]}" \
    --quiet --table "$dir/r$i.csv" --label "n=$i"
done
# The jobs' rows (~370 kB each) are in the database file, not only in the WAL.
check db-file-holds-the-data 0 "" -- test "$(stat -c %s "$mnt/crirl.db")" -gt 1000000
check wal-stays-small 0 "" -- test "$(stat -c %s "$mnt/crirl.db-wal")" -le 4194304

# Fill the disk; keep one more dataset to delete later.
check upload-spare 0 "sha256:" -- "$CRIRL" upload --server "$addr" "${taxi[@]}" --metadata copy=spare
spare=$("$CRIRL" upload --server "$addr" "${taxi[@]}" --metadata copy=spare 2>/dev/null |
        grep -o 'sha256:[0-9a-f]*' | head -1)
dd if=/dev/zero of="$mnt/filler" bs=64k >/dev/null 2>&1
check disk-is-full 0 "" -- test "$(df --output=avail -B1 "$mnt" | tail -1)" -lt 65536
# The WAL's kept pages may take a few more uploads; then one is refused.
up_rc=0
for i in $(seq 1 60); do
  "$CRIRL" upload --server "$addr" "${taxi[@]}" --metadata "copy=more-$i" >"$dir/up.out" 2>&1
  up_rc=$?
  [ "$up_rc" -ne 0 ] && break
done
check upload-on-full-disk 0 "disk is full" -- cat "$dir/up.out"
check upload-on-full-disk-exit 0 "" -- test "$up_rc" -eq 6
check refused-again-while-full 6 "the store's disk is full" -- \
  "$CRIRL" upload --server "$addr" "${taxi[@]}" --metadata copy=again
check list-still-works 0 "SUCCEEDED" -- "$CRIRL" list --server "$addr" --all
check delete-frees-space 0 "" -- "$CRIRL" datasets delete --server "$addr" "$spare"
check run-after-delete 0 "SUCCEEDED" -- "$CRIRL" run --server "$addr" --timeout 300 "${taxi[@]}" \
  --quiet --table "$dir/r15.csv" --label n=15

# kill -9 with the disk still full, then start again on it.
kill -9 "$server_pid"; wait "$server_pid" 2>/dev/null; server_pid=""
start_server "$mnt/crirl.db" second
check restart-lists-jobs 0 "SUCCEEDED" -- "$CRIRL" list --server "$addr" --all
check restart-result 0 "" -- "$CRIRL" result --server "$addr" \
  "$("$CRIRL" list --server "$addr" --all | grep -o 'job-[0-9a-f]*' | head -1)" --out "$dir/res.json"
rm -f "$mnt/filler"
check upload-after-space 0 "sha256:" -- "$CRIRL" upload --server "$addr" "${taxi[@]}" --metadata copy=after
check run-after-space 0 "SUCCEEDED" -- "$CRIRL" run --server "$addr" --timeout 300 "${taxi[@]}" \
  --quiet --table "$dir/r16.csv" --label n=16
stop_server second
finish
