#!/bin/sh
# Regenerates the figures of docs/chaos.md: about 12 minutes of one core (each command is also listed
# in docs/chaos.md beside its figure). Run from the repository root:
#   sh benchmarks/chaos_figures.sh [OUT_DIR]        (tables go to $TABLES, default /tmp)
set -e
GS=${GS:-gearsym}
OUT=${1:-docs/figures}
TAB=${TABLES:-/tmp}
for m in neither_shaft one_shaft; do
  $GS bifurcation $m --range 0.5 2.0 --step 0.005 --sweep both --quiet \
    --out $TAB/${m}_bifurcation.csv --plot $OUT/${m}_bifurcation.png
done
$GS bifurcation both_shafts --range 0.5 2.0 --step 0.01 --sweep both --quiet \
  --out $TAB/both_shafts_bifurcation.csv --plot $OUT/both_shafts_bifurcation.png
for z in 0.06 0.08 0.10 0.12; do
  $GS bifurcation micro_segment --set zeta=$z --range 0.2 2.0 --step 0.01 --sweep both \
    --transient 300 --lyapunov-periods 300 --ylim -10 60 --quiet \
    --out $TAB/micro_segment_zeta_${z}_bifurcation.csv --plot $OUT/micro_segment_zeta_${z}_bifurcation.png
done
$GS poincare neither_shaft --set omega=1.3 --points 2000 --plot $OUT/neither_shaft_poincare_1.3.png
$GS poincare one_shaft --set omega=1.24 --points 2000 --plot $OUT/one_shaft_poincare_1.24.png
$GS timeseries neither_shaft --set omega=1.3 --plot $OUT/neither_shaft_timeseries_1.3.png
$GS timeseries micro_segment --set zeta=0.06 --set omega=0.46 --plot $OUT/micro_segment_timeseries_0.46.png
