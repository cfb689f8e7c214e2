#!/usr/bin/env bash
# COCO annotations checked by the real client: pycocotools, in a virtualenv this script makes
# in a temporary folder and removes again (also on failure). Two small datasets: the varied
# rooms written by `generate --coco`, the thesis rooms given them afterwards by `parallax coco`.
#
# Run: bash tests/coco/run.sh   (needs python3 with venv and the package index; prints
# "coco: N passed, M failed" and exits non-zero on any failure)
set -uo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
PYTHON=${PYTHON:-python3}
PAIRS_VARIED=${COCO_PAIRS_VARIED:-12}
PAIRS_THESIS=${COCO_PAIRS_THESIS:-8}
WIDTH=160
HEIGHT=120

T=$(mktemp -d -t parallax-coco.XXXXXX) || { echo "coco: 0 passed, 1 failed"; exit 1; }
trap 'rm -rf "$T"' EXIT
# A step that fails before the checker runs is one failed check.
fail() {
    echo "FAILED: $*" >&2
    [ -f "$T/log" ] && tail -n 15 "$T/log" | sed 's/^/    /' >&2
    echo "coco: 0 passed, 1 failed"
    exit 1
}

(cd "$REPO" && cargo build --release --locked --bin parallax) >"$T/log" 2>&1 ||
    fail "cargo build --release failed"
BIN=${CARGO_TARGET_DIR:-$REPO/target}/release/parallax
[ -x "$BIN" ] || fail "no parallax binary at $BIN"

"$PYTHON" -m venv "$T/venv" >"$T/log" 2>&1 || fail "$PYTHON -m venv failed"
"$T/venv/bin/pip" install -q --disable-pip-version-check \
    pycocotools==2.0.11 numpy==2.4.6 pillow==13.0.0 >"$T/log" 2>&1 ||
    fail "pip install pycocotools numpy pillow failed"

cd "$REPO" || fail "cannot enter $REPO"
"$BIN" generate scenes/scenes/varied-rooms.json --out "$T/varied" --pairs "$PAIRS_VARIED" \
    --width $WIDTH --height $HEIGHT --coco --quiet >"$T/log" 2>&1 ||
    fail "generate --coco of the varied rooms failed"
"$BIN" generate --out "$T/thesis" --pairs "$PAIRS_THESIS" --width $WIDTH --height $HEIGHT \
    --quiet >"$T/log" 2>&1 || fail "generate of the thesis rooms failed"
"$BIN" coco "$T/thesis" >"$T/log" 2>&1 || fail "parallax coco on the thesis rooms failed"
"$BIN" verify "$T/thesis" --sample 2 --quiet >"$T/log" 2>&1 ||
    fail "verify after parallax coco failed"

"$T/venv/bin/python" "$REPO/tests/coco/check.py" "$T/varied" "$T/thesis"
