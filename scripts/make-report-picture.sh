#!/usr/bin/env bash
# The README's picture of the report: the built-in study's report.html, top of the page, rendered
# by headless Chromium at 1400 px. Run after a change that alters the report's look.
set -euo pipefail
cd "$(dirname "$0")/.."
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
cargo run --release -q -p stiction -- compare --out "$out/study" --quiet 2>/dev/null \
    || cargo run --release -q -p stiction -- compare --out "$out/study" >/dev/null
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1400,1500 \
    --screenshot="$out/report.png" "file://$out/study/report.html" 2>/dev/null
cp "$out/report.png" crates/stiction/assets/figures/report.png
echo "wrote crates/stiction/assets/figures/report.png"
