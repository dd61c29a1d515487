#!/bin/sh
# Build the bundle and use it as a new user would: render the demo, run the hrt command,
# and report the bundle's size and start times. Run on demand (not in CI), from anywhere:
#
#   packaging/smoke.sh [OUT]          # OUT defaults to /tmp/hrt-gui-smoke
#
# PYTHON selects the interpreter (default: python3; the venv with PyInstaller and numba).
# NUMBA=1 bundles numba instead of the ahead-of-time kernels of packaging/build_aot.py.
# ICU=0 keeps Qt's full ICU data instead of the reduced library of packaging/build_icu.py
# (built when icupkg and cc are there).
# Everything runs at the lowest CPU priority: building takes several minutes.
set -eu

ROOT=$(cd "$(dirname "$0")/.." && pwd)
OUT=$(mkdir -p "${1:-/tmp/hrt-gui-smoke}" && cd "${1:-/tmp/hrt-gui-smoke}" && pwd)
PYTHON=${PYTHON:-python3}
BUNDLE="$OUT/dist/hrt-gui"
export PYTHONPATH="$ROOT"

now() { date +%s.%N; }
since() { echo "$(now) $1" | awk '{printf "%.1f s", $1 - $2}'; }

cd "$ROOT"
rm -rf "$OUT/dist" "$OUT/build" "$OUT/icu" "$OUT/cache" "$OUT/run" "$OUT/hrt-gui.log" \
    "$OUT/model.json" "$OUT/drive.csv"
if [ "${NUMBA:-0}" = 1 ]; then
    unset HRT_AOT_DIR
    echo "== bundle with numba (kernels compiled on first start)"
else
    nice -n 19 "$PYTHON" packaging/build_aot.py --out "$OUT/aot"
    export HRT_AOT_DIR="$OUT/aot"
    echo "== bundle with ahead-of-time kernels"
fi
if [ "${ICU:-1}" = 1 ] && command -v icupkg > /dev/null && command -v cc > /dev/null; then
    nice -n 19 "$PYTHON" packaging/build_icu.py --out "$OUT/icu"
    export HRT_ICU_DIR="$OUT/icu"
else
    unset HRT_ICU_DIR
    echo "== Qt's full ICU data (ICU=0, or no icupkg/cc)"
fi
t=$(now)
nice -n 19 "$PYTHON" -m PyInstaller --noconfirm --log-level WARN \
    --distpath "$OUT/dist" --workpath "$OUT/build" packaging/hrt-gui.spec
echo "build: $(since "$t")"
unset PYTHONPATH HRT_AOT_DIR HRT_ICU_DIR

# A fresh user: own cache, settings and data folders; run from an unrelated folder.
# (Qt's offscreen platform logs to stderr; that goes to OUT/hrt-gui.log.)
export XDG_CACHE_HOME="$OUT/cache" XDG_CONFIG_HOME="$OUT/run/config"
export XDG_DATA_HOME="$OUT/run/data" QT_QPA_PLATFORM=offscreen
mkdir -p "$OUT/run/elsewhere"

echo "size: $(du -sh "$BUNDLE" | cut -f1) unpacked ($(du -sb "$BUNDLE" | cut -f1) bytes)"
echo "largest parts of _internal/:"
du -sm "$BUNDLE"/_internal/* | sort -rn | head -8 | awk '{printf "  %5s MB  %s\n", $1, $2}' |
    sed "s|$BUNDLE/_internal/||"
for mod in numba llvmlite matplotlib PIL; do
    if [ -e "$BUNDLE/_internal/$mod" ]; then echo "  contains $mod"; fi
done

cd "$OUT/run"
t=$(now); HRT_GUI_QUIT_AFTER_SHOW=1 nice -n 19 "$BUNDLE/hrt-gui" --demo 2>> "$OUT/hrt-gui.log"
echo "first window, cold (first start after the build): $(since "$t")"
t=$(now); HRT_GUI_QUIT_AFTER_SHOW=1 nice -n 19 "$BUNDLE/hrt-gui" --demo 2>> "$OUT/hrt-gui.log"
echo "first window, warm: $(since "$t")"
cd "$OUT/run/elsewhere"
t=$(now); HRT_GUI_QUIT_AFTER_SHOW=1 nice -n 19 "$BUNDLE/hrt-gui" --demo 2>> "$OUT/hrt-gui.log"
echo "first window, warm, started from another folder: $(since "$t")"

t=$(now); nice -n 19 "$BUNDLE/hrt-gui" --demo --screenshot "$OUT/demo.png" 2>> "$OUT/hrt-gui.log"
echo "demo rendered (fits + 2 iterations) to $OUT/demo.png: $(since "$t")"

t=$(now); nice -n 19 "$BUNDLE/hrt" --help > "$OUT/hrt-help.txt"
echo "hrt --help: $(since "$t"), $(wc -l < "$OUT/hrt-help.txt") lines"
t=$(now)
nice -n 19 "$BUNDLE/hrt" simulate specimen --velocity 5 --breaking-force 50e3 -o "$OUT/shot.csv"
echo "hrt simulate specimen: $(since "$t"), $(grep -vc '^#' "$OUT/shot.csv") CSV rows"
# Identification and one learning iteration use python-control (matplotlib is a placeholder).
S="$ROOT/sample_data"
t=$(now)
nice -n 19 "$BUNDLE/hrt" identify --calibration "$S"/identification/calibration/*.csv \
    --shut-valve "$S/identification/shut_valve.csv" \
    --square-wave "$S"/identification/square_wave/*.csv \
    --specimen "$S"/identification/specimen/*.csv -o "$OUT/model.json" > "$OUT/identify.txt"
echo "hrt identify (sample_data): $(since "$t"), $(tail -1 "$OUT/identify.txt")"
t=$(now)
nice -n 19 "$BUNDLE/hrt" iterate --model "$OUT/model.json" \
    --drive "$S/table1/initial_5.0m_s_50kN.csv" --record "$S/table1/initial_5.0m_s_50kN.csv" \
    --velocity 5 -o "$OUT/drive.csv" > "$OUT/iterate.txt"
echo "hrt iterate (model-based): $(since "$t"), $(grep -vc '^#' "$OUT/drive.csv") drive rows"
if nice -n 19 "$BUNDLE/hrt" simulate specimen --velocity 5 --breaking-force x -o "$OUT/bad.csv" \
    2> "$OUT/bad.txt"; then
    echo "FAIL: a bad argument was accepted"; exit 1
else
    echo "bad argument: exit $? with: $(head -c 200 "$OUT/bad.txt")"
fi
test -f "$BUNDLE/_internal/docs/user-guide.html" && echo "user guide: docs/user-guide.html"
test -d "$BUNDLE/_internal/sample_data" &&
    echo "sample data: $(find "$BUNDLE/_internal/sample_data" -name '*.csv' | wc -l) records"
