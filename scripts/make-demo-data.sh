#!/usr/bin/env bash
# Regenerates the simulated demo data in testdata/ with the simulator (the
# same seeds give the same files): the pivot recording with outliers, the
# phantom mesh, a landmark session with the model landmarks, and a sweep.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${PIVOTAL_BUILD_DIR:-$root/build}/apps/pivotal"
cd "$root"
(cd testdata && "$bin" simulate pivot -o pivot_demo.igs.mha --truth pivot_demo.truth.json --samples 600 \
  --outlier-fraction 0.15 --invalid-fraction 0.02 --position-noise-mm 0.15 --orientation-noise-deg 0.1 --seed 2026)
"$bin" simulate phantom -o testdata/phantom.stl
"$bin" simulate landmarks --mesh testdata/phantom.stl -o testdata/landmarks_demo.igs.mha \
  --truth testdata/landmarks_demo.truth.json --model-landmarks testdata/phantom_landmarks.mrk.json \
  --count 6 --labels P1,P2,P3,P4,P5,P6 --tip-radius-mm 1.5 \
  --position-noise-mm 0.1 --orientation-noise-deg 0.05 --dropout-fraction 0.02 --seed 2026
"$bin" simulate sweep --mesh testdata/phantom.stl -o testdata/sweep_demo.igs.mha \
  --truth testdata/sweep_demo.truth.json --tip-radius-mm 1.5 --position-noise-mm 0.1 \
  --orientation-noise-deg 0.05 --dropout-fraction 0.02 --strokes 10 --seed 2026
