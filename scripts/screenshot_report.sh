#!/usr/bin/env bash
# Screenshot of the demo report in headless Chromium (Debian: apt-get install chromium).
# Usage: scripts/screenshot_report.sh [REPORT.html] [OUT.png]
set -euo pipefail
report=$(realpath "${1:-outputs/demo/report.html}")
out=$(realpath -m "${2:-outputs/demo/report_screenshot.png}")
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "error: chromium not found (apt-get install chromium)" >&2; exit 2; }
"$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1200,3200 \
    --screenshot="$out" "file://$report" 2>/dev/null
echo "wrote $out"
