#!/bin/sh
# Regenerates the figures of docs/chaos.md (long: about two hours of one core).
# Run from the repository root: sh benchmarks/chaos_figures.sh [OUT_DIR]
set -e
GS=${GS:-gearsym}
OUT=${1:-docs/figures}
TAB=${TABLES:-/tmp}
for m in neither_shaft one_shaft both_shafts; do
  $GS bifurcation $m --range 0.5 2.0 --step 0.005 --sweep both --quiet \
    --out $TAB/${m}_bifurcation.csv --plot $OUT/${m}_bifurcation.png
done
for z in 0.06 0.08 0.10 0.12; do
  $GS bifurcation micro_segment --set zeta=$z --range 0.2 2.0 --step 0.01 --sweep both \
    --transient 300 --lyapunov-periods 300 --quiet \
    --out $TAB/micro_segment_zeta_${z}_bifurcation.csv --plot $OUT/micro_segment_zeta_${z}_bifurcation.png
done
$GS poincare neither_shaft --set omega=1.3 --points 2000 --plot $OUT/neither_shaft_poincare_1.3.png
$GS poincare one_shaft --set omega=1.32 --points 2000 --plot $OUT/one_shaft_poincare_1.32.png
$GS timeseries neither_shaft --set omega=1.3 --plot $OUT/neither_shaft_timeseries_1.3.png
$GS timeseries micro_segment --set zeta=0.06 --set omega=0.72 --plot $OUT/micro_segment_timeseries_0.72.png
