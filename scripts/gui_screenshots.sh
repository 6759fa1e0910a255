#!/usr/bin/env bash
# Retakes the desktop application's screenshots that docs/gui/ shows (docs/images/gui_*.png).
#   scripts/gui_screenshots.sh [DEMO_DIR | RUN.h5]   default: stun-demo, `stun demo`'s folder
# A folder stands for its run.h5; the val_run.h5 beside it calibrates the Accept tab.
# Every picture is `stun gui RUN --screenshot DIR --platform offscreen ...` (no display needed);
# all are rendered first, then copied, so a failure changes nothing in docs/images/.
# Environment:
#   STUN=build/app/stun     the program        OUT=docs/images   where the pictures go
#   WIDTH=1400 HEIGHT=970   the window         QUERY=906         the query of the pair view
#   AGAINST=teacher:l2 AGAINST_QUERY=3         the method-against-method pictures
#   SLICE='limited_view = close-wall'          the slice pictures
#   MSLS_RUN=FILE      also gui_msls_overview.png, from a run embedded from an MSLS folder
#   TABLE1_RUN=FILE    also gui_table1_overview.png, from `stun experiment table1`'s seed1/run.h5
#   (and report_reliability_demo.png, report_gallery_demo.png from RUN's report/figures)
#   GUI_TEST=FILE      the GUI test program (default build/tests/ui/test_ui_gui, when built):
#                      also gui_train_dialog.png, which the test draws (STUN_GUI_SHOT_DIR)
set -euo pipefail

if [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi
if [ $# -gt 1 ]; then
  echo "gui_screenshots.sh: one run file or demo folder, got $#" >&2
  exit 2
fi

root=$(cd "$(dirname "$0")/.." && pwd)
STUN=${STUN:-$root/build/app/stun}
OUT=${OUT:-$root/docs/images}
WIDTH=${WIDTH:-1400}
HEIGHT=${HEIGHT:-970}
QUERY=${QUERY:-906}
AGAINST=${AGAINST:-teacher:l2}
AGAINST_QUERY=${AGAINST_QUERY:-3}
SLICE=${SLICE:-limited_view = close-wall}
GUI_TEST=${GUI_TEST:-$root/build/tests/ui/test_ui_gui}

run=${1:-stun-demo}
if [ -d "$run" ]; then run=$run/run.h5; fi
if [ ! -f "$run" ]; then
  echo "gui_screenshots.sh: $run: no such run file (run 'stun demo' first, or name a run file)" >&2
  exit 1
fi
if [ ! -x "$STUN" ]; then
  echo "gui_screenshots.sh: $STUN: no such program (build it, or set STUN=)" >&2
  exit 1
fi
for extra in "${MSLS_RUN:-}" "${TABLE1_RUN:-}"; do
  if [ -n "$extra" ] && [ ! -f "$extra" ]; then
    echo "gui_screenshots.sh: $extra: no such run file" >&2
    exit 1
  fi
done
mkdir -p "$OUT"

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# shoot PASS HEIGHT [RUN] [stun gui options...]: every view into $tmp/PASS/<view>.png
# (overview, reliability, histogram_spread, precision_recall, cleaning, decision, accept, map,
# training, attributes, versus: the whole window with that tab in front; query_browser,
# pair_view, database_browser: the dock alone; without RUN only start.png).
shoot() {
  local pass=$1 height=$2
  shift 2
  echo "gui_screenshots.sh: $pass: stun gui $* --height $height" >&2
  "$STUN" gui "$@" --screenshot "$tmp/$pass" --platform offscreen \
    --width "$WIDTH" --height "$height" >/dev/null
}

shoot start "$HEIGHT"
shoot plain "$HEIGHT" "$run" --derived none
shoot plain_query "$HEIGHT" "$run" --derived none --query "$QUERY"
shoot derived "$HEIGHT" "$run"
shoot against 1150 "$run" --against "$AGAINST" --query "$AGAINST_QUERY"
shoot slice "$HEIGHT" "$run" --slice "$SLICE"
shoot overlay "$HEIGHT" "$run" --slice "$SLICE" --overlay
if [ -n "${MSLS_RUN:-}" ]; then shoot msls 1500 "$MSLS_RUN" --derived none; fi
if [ -n "${TABLE1_RUN:-}" ]; then shoot table1 "$HEIGHT" "$TABLE1_RUN"; fi

# The Train dialog is no view: the GUI test draws it into STUN_GUI_SHOT_DIR. Optional.
if [ -x "$GUI_TEST" ]; then
  echo "gui_screenshots.sh: dialog: $GUI_TEST trainDialogCoversEveryTrainer" >&2
  mkdir -p "$tmp/dialog"
  if ! STUN_GUI_SHOT_DIR="$tmp/dialog" QT_QPA_PLATFORM=offscreen STUN_BINARY="$STUN" \
    STUN_TEST_SOURCE_DIR="$root/tests" "$GUI_TEST" trainDialogCoversEveryTrainer >/dev/null; then
    echo "gui_screenshots.sh: the GUI test failed: gui_train_dialog.png is kept as it was" >&2
    rm -f "$tmp/dialog/train_dialog.png"
  fi
else
  echo "gui_screenshots.sh: no $GUI_TEST: gui_train_dialog.png is kept as it was" >&2
fi

# PASS VIEW DOCS_NAME: the picture each page of docs/gui/ shows.
mapping="
start        start             gui_start
plain_query  overview          gui_overview
plain        overview          gui_overview_collapse
plain_query  reliability       gui_reliability
plain_query  histogram_spread  gui_histogram_spread
plain_query  precision_recall  gui_precision_recall
plain_query  cleaning          gui_cleaning
plain_query  map               gui_map
plain_query  pair_view         gui_pair_view
plain_query  query_browser     gui_query_browser
derived      overview          gui_overview_derived
derived      decision          gui_decision
derived      accept            gui_accept
derived      training          gui_training_student
derived      attributes        gui_attributes
derived      database_browser  gui_database_browser
against      versus            gui_versus
against      map               gui_map_database
slice        reliability       gui_slice
overlay      reliability       gui_slice_overlay
msls         overview          gui_msls_overview
table1       overview          gui_table1_overview
dialog       train_dialog      gui_train_dialog
"
# Check first, copy after: a missing picture stops before docs/images/ changes.
while read -r pass view name; do
  if [ -z "$pass" ] || [ ! -d "$tmp/$pass" ]; then continue; fi  # an optional pass not asked for
  if [ "$pass" = dialog ]; then continue; fi                       # optional: checked above
  if [ ! -f "$tmp/$pass/$view.png" ]; then
    echo "gui_screenshots.sh: $pass wrote no $view.png" >&2
    exit 1
  fi
done <<<"$mapping"
while read -r pass view name; do
  if [ -z "$pass" ] || [ ! -f "$tmp/$pass/$view.png" ]; then continue; fi
  cp "$tmp/$pass/$view.png" "$OUT/$name.png"
  echo "$OUT/$name.png"
done <<<"$mapping"

# The report's figures that docs/commands/report.md shows, when the run's
# folder holds the report `stun demo` (or `stun report --out DIR/report`) wrote.
report=$(dirname "$run")/report/figures
if [ -f "$report/reliability_recall_1.png" ] && [ -f "$report/gallery_stun.png" ]; then
  cp "$report/reliability_recall_1.png" "$OUT/report_reliability_demo.png"
  cp "$report/gallery_stun.png" "$OUT/report_gallery_demo.png"
  echo "$OUT/report_reliability_demo.png"
  echo "$OUT/report_gallery_demo.png"
fi
