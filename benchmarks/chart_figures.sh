#!/bin/sh
# Regenerates the figures of docs/charts.md (each command is also listed there beside its figure).
# Run from the repository root:
#   sh benchmarks/chart_figures.sh [OUT_DIR]        (tables go to $TABLES, default /tmp)
set -e
GS=${GS:-gearsym}
OUT=${1:-docs/figures}
TAB=${TABLES:-/tmp}
$GS chart neither_shaft --x omega 0.5 2.0 --y zeta 0.02 0.3 --quiet \
  --out $TAB/neither_shaft_chart.csv --plot $OUT/neither_shaft_chart.png
$GS chart micro_segment --x omega 0.2 2.0 --y zeta 0.04 0.14 --seeds 2 --quiet \
  --out $TAB/micro_segment_chart.csv --plot $OUT/micro_segment_chart.png
$GS chart micro_segment --x omega 0.3 1.0 --y zeta 0.06 0.12 --seeds 2 --resolution 120 --quiet \
  --out $TAB/micro_segment_chart_zoom.csv --plot $OUT/micro_segment_chart_zoom.png
$GS chart both_shafts --x omega 0.5 2.0 --y ks2 0.05 0.5 --quiet \
  --out $TAB/both_shafts_chart.csv --plot $OUT/both_shafts_chart.png
$GS basins neither_shaft --set omega=0.79 --grid x_m -10 6 60 --grid x_m_d -6 6 60 --quiet \
  --out $TAB/neither_shaft_basins_0.79.csv --plot $OUT/neither_shaft_basins_0.79.png
