#!/usr/bin/env bash
# Build an interface package (default: msgs/, i.e. traction_msgs) with CMake +
# rosidl against the venv as the prefix, and install it into the venv.
#
#   tools/build_msgs.sh [SOURCE_DIR [BUILD_DIR [VENV]]]
#
# Nothing is installed unless configure and build both succeed; on failure the
# tail of the log and the log's path are printed and the exit code is 1.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SRC="${1:-$ROOT/msgs}"
BUILD="${2:-$ROOT/build/msgs}"
VENV="${3:-$ROOT/.venv}"
PY="$VENV/bin/python"

fail() {
    echo "[setup] ERROR: $*" >&2
    exit 1
}
command -v cmake >/dev/null 2>&1 || fail "cmake is needed to build $SRC (Debian: apt-get install cmake build-essential)"
[ -x "$PY" ] || fail "no Python in $VENV: run tools/bootstrap.sh first"
[ -f "$SRC/package.xml" ] || fail "$SRC is not an interface package (no package.xml)"

rm -rf "$BUILD"
mkdir -p "$BUILD"
LOG="$BUILD/build.log"
NUMPY_INC="$("$PY" -c 'import numpy; print(numpy.get_include())')"
export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
if ! cmake -S "$SRC" -B "$BUILD" \
    -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
    -DPython3_EXECUTABLE="$PY" -DPython3_NumPy_INCLUDE_DIRS="$NUMPY_INC" \
    -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release >"$LOG" 2>&1; then
    detail="$(grep -A3 "Error processing" "$LOG" | sed 's/^ *//' | head -n 6 || true)"
    if [ -n "$detail" ]; then
        echo "$detail" >&2
        name="$(printf '%s' "$detail" | grep -o "of '[A-Za-z0-9_]*/[A-Za-z0-9_]*'" | head -n 1 | sed "s|.*/||; s|'||g" || true)"
        [ -z "$name" ] || echo "in file: $SRC/msg/$name.msg" >&2
    else
        grep -E "CMake Error|error:" -A4 "$LOG" | head -n 20 >&2 || tail -n 20 "$LOG" >&2
    fi
    fail "configuring $SRC failed (a bad .msg file is the usual cause; the lines above name it). Full log: $LOG"
fi
if ! cmake --build "$BUILD" -j "$(nproc)" >>"$LOG" 2>&1; then
    grep -E "error|Error" "$LOG" | head -n 15 >&2 || tail -n 20 "$LOG" >&2
    fail "compiling $SRC failed; full log: $LOG"
fi
cmake --install "$BUILD" >>"$LOG" 2>&1 || fail "installing $SRC into $VENV failed; full log: $LOG"
