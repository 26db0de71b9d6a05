#!/usr/bin/env bash
# All or nothing under load: TRIES renders of the built-in default scene
# into one output directory, each sent SIGINT or SIGTERM (drawn at random)
# at a random moment, with BUSY busy processes beside them. After each try
# it counts what the run left (staging directories and temporary files)
# and checks that the directory holds one whole set of outputs: every map
# and array of one resolution and the summary.json of that resolution.
#
#   bash benches/interrupts.sh [OUT_DIR]
#
# Environment:
#   TRIES=40              renders to interrupt
#   BUSY=2                busy processes beside them
#   RESOLUTIONS="1024x512 1000x500"  the runs draw one of these, so that
#                         two sets of outputs can be told apart
#   FLAGS="--npz"         more render flags (e.g. "--npz --format png,exr")
#   ALHAZEN_BIN=...       the binary (default: target/release/alhazen,
#                         built if missing)
#
# Each signal lands at a uniform random moment in [0, 1.2 × the wall time
# of a whole run] (the shortest of three, measured first with the busy
# processes running), so that some runs finish before their signal. It prints one line per try and, last,
#   leftovers: K of TRIES   mixed sets: M of TRIES
# (issue 20's target: 0 and 0).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/bench-interrupts}"
tries="${TRIES:-40}"
busy="${BUSY:-2}"
read -r -a resolutions <<< "${RESOLUTIONS:-1024x512 1000x500}"
read -r -a flags <<< "${FLAGS:---npz}"
bin="${ALHAZEN_BIN:-target/release/alhazen}"
if [ ! -x "$bin" ]; then
    cargo build --release
fi
export NODEVICE_SELECT=1
rm -rf "$out"
mkdir -p "$out"

busy_pids=()
stop_busy() {
    for pid in "${busy_pids[@]}"; do
        kill "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
}
trap stop_busy EXIT
for _ in $(seq "$busy"); do
    (while :; do :; done) &
    busy_pids+=("$!")
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); $busy busy processes; $(nproc) cores"

# The contents of a set of outputs in DIR: one line per file with its
# hash (an .npz by its arrays, whose zip entries carry times), then the
# resolution its summary.json gives; summary.json itself differs per run.
fingerprint() {
    python3 - "$1" <<'EOF'
import hashlib, json, os, sys, zipfile
d = sys.argv[1]
for name in sorted(os.listdir(d)):
    path = os.path.join(d, name)
    if name == "summary.json" or not os.path.isfile(path):
        continue
    h = hashlib.sha256()
    if name.endswith(".npz"):
        with zipfile.ZipFile(path) as z:
            for entry in z.namelist():
                h.update(entry.encode() + z.read(entry))
    else:
        with open(path, "rb") as f:
            h.update(f.read())
    print(name, h.hexdigest())
try:
    with open(os.path.join(d, "summary.json")) as f:
        print("resolution", json.load(f)["receivers"][0]["resolution"])
except (OSError, ValueError, KeyError, IndexError):
    print("resolution none")
EOF
}

render() { # DIR RESOLUTION
    "$bin" render --resolution "$2" "${flags[@]}" --out "$1" > /dev/null 2>> "$out/stderr.log"
}

# One whole reference run per resolution (its set), and the first run into
# the target directory: the shortest of their wall times sets the window.
declare -A sets
target="$out/target"
shortest=
for r in "${resolutions[@]}" first; do
    dir="$out/reference-$r"
    [ "$r" = first ] && { r=${resolutions[0]}; dir=$target; }
    start=$(date +%s%N)
    render "$dir" "$r"
    took=$(( ($(date +%s%N) - start) / 1000000 ))
    echo "a whole run at $r: $took ms"
    if [ -z "$shortest" ] || (( took < shortest )); then shortest=$took; fi
    [ "$dir" = "$target" ] || sets[$r]=$(fingerprint "$dir")
done

leftovers=0
mixed=0
for k in $(seq "$tries"); do
    r=${resolutions[RANDOM % ${#resolutions[@]}]}
    signal=$([ $((RANDOM % 2)) = 0 ] && echo INT || echo TERM)
    delay_ms=$(( (RANDOM * 32768 + RANDOM) % (shortest * 12 / 10 + 1) ))
    # Not through the function: $! is then the binary itself.
    "$bin" render --resolution "$r" "${flags[@]}" --out "$target" \
        > /dev/null 2>> "$out/stderr.log" &
    pid=$!
    sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
    kill -"$signal" "$pid" 2>/dev/null || true
    code=0
    wait "$pid" || code=$?
    left=$(find "$target" -maxdepth 1 \( -name '.alhazen-staging-*' -o -name '*.tmp' \) | wc -l)
    now=$(fingerprint "$target")
    whole=no
    for s in "${resolutions[@]}"; do
        [ "$now" = "${sets[$s]}" ] && whole="$s"
    done
    (( left > 0 )) && leftovers=$((leftovers + 1))
    [ "$whole" = no ] && mixed=$((mixed + 1))
    printf 'try %2d: %-4s after %5d ms, exit %3d, leftovers %d, whole set: %s\n' \
        "$k" "$signal" "$delay_ms" "$code" "$left" "$whole"
done
echo "leftovers: $leftovers of $tries   mixed sets: $mixed of $tries"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
