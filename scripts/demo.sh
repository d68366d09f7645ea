#!/usr/bin/env bash
# `make demo`: the whole method on the built-in objects with the shipped weights
# (ncf demo: synthesise an occluded test split, estimate with NCF, BL-full and BL-visib,
# evaluate with the BOP metrics, analyse occlusion, write report.html).
set -euo pipefail
out=${1:-outputs/demo}
began=$(date +%s)
.venv/bin/ncf demo --out "$out"
echo "make demo: $(( $(date +%s) - began )) s; open $out/report.html"
