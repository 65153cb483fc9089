#!/usr/bin/env bash
# Trajectory formats through the crirl CLI on real files: `crirl convert`
# between every format gives the same CSV bit for bit, `crirl solve` on the
# Minari / D4RL HDF5, npz and JSONL copies of a Taxi dataset writes the same
# reward table as on the CSV, --column reads a Gym-style CSV, broken files
# exit 3 naming the file, and `crirl plot` writes the pictures.
# Usage: formats_cli_test.sh path/to/crirl SOURCE_DIR
set -u
source "$(dirname "$0")/lib.sh"
script_args CRIRL SRC -- "$@"
PYTHON=/usr/bin/python3; [ -x "$PYTHON" ] || PYTHON=python3
F=$dir/fixtures
if ! "$PYTHON" "$SRC/tests/core/formats/make_fixtures.py" "$F" >/dev/null; then
  echo "FAIL make_fixtures.py (python3-h5py, python3-numpy)"; echo "0 passed, 1 failed"; exit 1
fi

same() {  # name file_a file_b
  if cmp -s "$2" "$3"; then passed=$((passed+1)); else
    failed=$((failed+1)); echo "FAIL $1: $2 and $3 differ"; diff "$2" "$3" | head -5; fi
}

check "version" 0 "crirl 0." -- "$CRIRL" --version

# convert: every format of the same data -> the same CSV.
check "convert-csv" 0 "finite data, 4 episodes, 16 steps" -- "$CRIRL" convert "$F/finite.csv" "$dir/ref.csv"
for f in finite_minari.h5 finite_d4rl.hdf5 finite.npz finite_steps.jsonl finite_episodes.jsonl finite.tsv; do
  check "convert-$f" 0 "converted" -- "$CRIRL" convert "$F/$f" "$dir/$f.csv"
  same "convert-$f-same" "$dir/ref.csv" "$dir/$f.csv"
done
check "convert-continuous" 0 "continuous data, 3 episodes" -- "$CRIRL" convert "$F/continuous.csv" "$dir/cref.csv"
for f in continuous_minari.h5 continuous_d4rl.h5 continuous.npz continuous.jsonl; do
  check "convert-$f" 0 "converted" -- "$CRIRL" convert "$F/$f" "$dir/$f.csv"
  same "convert-$f-same" "$dir/cref.csv" "$dir/$f.csv"
done
# Round trip through our writers (csv -> h5 -> npz -> jsonl -> csv).
"$CRIRL" convert --quiet "$dir/ref.csv" "$dir/rt.h5" && "$CRIRL" convert --quiet "$dir/rt.h5" "$dir/rt.npz" &&
  "$CRIRL" convert --quiet "$dir/rt.npz" "$dir/rt.jsonl" && "$CRIRL" convert --quiet "$dir/rt.jsonl" "$dir/rt.csv"
same "round-trip" "$dir/ref.csv" "$dir/rt.csv"

# Foreign CSV: refused with a pointer to --column, read with the mapping.
check "gym-csv-refused" 3 "finite_gym.csv:1" -- "$CRIRL" convert "$F/finite_gym.csv" "$dir/g.csv"
check "gym-csv-mapped" 0 "4 episodes, 16 steps" -- "$CRIRL" convert "$F/finite_gym.csv" "$dir/g.csv" \
  --column episode=episode_id --column t=step --column state=observation --column done=terminated --column=-=truncated
same "gym-csv-same" "$dir/ref.csv" "$dir/g.csv"
check "bad-column-spec" 3 "is not FIELD=NAME" -- "$CRIRL" convert "$F/finite.csv" "$dir/x.csv" --column state

# Broken and mislabelled files: exit 3 with the file named, never a crash.
check "truncated-h5" 3 "truncated.h5" -- "$CRIRL" convert "$F/truncated.h5" "$dir/x.csv"
check "csv-named-h5" 3 "not an HDF5 file" -- "$CRIRL" convert "$F/csv_named.h5" "$dir/x.csv"
check "format-override" 0 "1 episodes" -- "$CRIRL" convert --format csv "$F/csv_named.h5" "$dir/x.csv"
check "truncated-npz" 3 "truncated.npz" -- "$CRIRL" convert "$F/truncated.npz" "$dir/x.csv"
check "dict-obs" 3 "a group with keys [position, velocity]" -- "$CRIRL" convert "$F/dict_obs.h5" "$dir/x.csv"
check "string-actions" 3 "episode_0/actions: string data" -- "$CRIRL" convert "$F/string_actions.h5" "$dir/x.csv"
check "out-of-range" 3 "episode_1/actions[1]: action 7 is out of range [0, 3)" -- "$CRIRL" convert "$F/out_of_range.h5" "$dir/x.csv"
check "object-npz" 3 "obs.npy: an object array" -- "$CRIRL" convert "$F/object_obs.npz" "$dir/x.csv"
check "unknown-ext" 3 "pass --format" -- "$CRIRL" convert "$F/finite.csv" "$dir/x.parquet"

# solve on every format of a Taxi dataset: the same reward table.
"$CRIRL" taxi generate --episodes 30 --eps 0.1 --seed 3 --out "$dir/taxi" >/dev/null
T=$dir/taxi/trajectories.csv
for ext in h5 npz jsonl; do "$CRIRL" convert --quiet --num-states 501 --num-actions 6 "$T" "$dir/taxi/t.$ext"; done
SOLVE=(solve --features "$dir/taxi/features.csv" --num-states 501 --num-actions 6 --absorbing-state 500
       --eps 0.1 --quiet)
check "solve-csv" 0 "" -- "$CRIRL" "${SOLVE[@]}" --trajectories "$T" --table "$dir/r_csv.csv"
for ext in h5 npz jsonl; do
  check "solve-$ext" 0 "" -- "$CRIRL" "${SOLVE[@]}" --trajectories "$dir/taxi/t.$ext" --table "$dir/r_$ext.csv"
  same "solve-$ext-same-table" "$dir/r_csv.csv" "$dir/r_$ext.csv"
done

# Pictures.
check "plot-taxi" 0 "wrote" -- "$CRIRL" plot taxi --table "$dir/r_csv.csv" --out "$dir/taxi.svg"
n=$(grep -c ">passenger " "$dir/taxi.svg" 2>/dev/null || echo 0)
if [ "$n" -eq 20 ]; then passed=$((passed+1)); else failed=$((failed+1)); echo "FAIL plot-taxi: $n panels, want 20"; fi
check "plot-taxi-bad-table" 3 "Taxi needs 500 or 501 x 6" -- "$CRIRL" plot taxi --table "$dir/taxi/features.csv" --out "$dir/x.svg"
finish
