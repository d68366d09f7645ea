#!/usr/bin/env bash
# Trains the demo's models (DemoRecipe in ncf/demo.py) and copies them into ncf/weights.
# Usage: experiments/train_demo_weights.sh [METHODS...]   (default: ncf bl-full bl-visib)
set -euo pipefail
out=outputs/demo_training
methods=${*:-ncf bl-full bl-visib}
.venv/bin/python - "$out" $methods <<'PY'
import sys
from pathlib import Path
from ncf.app.demo import DemoRecipe, OBJECTS, synthesize_split, train_models
out, methods = Path(sys.argv[1]), tuple(sys.argv[2:])
r = DemoRecipe()
synthesize_split(out / "data", "train_synth", r.train_images, r.train_seed, r, workers=2)
synthesize_split(out / "data", "val_synth", r.val_images, r.val_seed, r, workers=2)
train_models(out / "data", out / "runs", r, methods=methods, objects=OBJECTS,
             progress=lambda name, step, total: print(f"\r{name}: {step}/{total}", end="", flush=True))
print()
PY
for run in "$out"/runs/*; do
    name=$(basename "$run")
    mkdir -p "ncf/weights/$name"
    cp "$run/weights.safetensors" "$run/config.json" "ncf/weights/$name/"
    cp "$run/val.csv" "ncf/weights/$name/" 2>/dev/null || true
done
du -sh ncf/weights
