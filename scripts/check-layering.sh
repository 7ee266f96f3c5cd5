#!/usr/bin/env bash
# Holds the layering of the tree (README, "Layout"): every #include in
#   libcal/    names libcal's own headers only (Eigen and the standard library);
#   pipeline/  names no stage above its own, and nothing of apps/;
#              a private header ("foo.h") must sit in the stage's own src/;
#   apps/      may use every stage.
# The stages, lowest first; each may use those before it:
#   io, calibrate, digitize, register, report, batch; simulate uses io only.
# Prints each offending include as FILE:LINE and exits 1; exits 0 when clean.
# Usage: scripts/check-layering.sh [ROOT]   (ROOT: the project, default ..)
#        scripts/check-layering.sh --self-test
#   plants one offending include of each kind in a copy of the tree and checks
#   that each is named (CTest runs this).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [ "${1:-}" = "--self-test" ]; then
  copy="$(mktemp -d)"
  trap 'rm -rf "$copy"' EXIT
  (cd "$here/.." && cp -r --parents libcal pipeline apps "$copy"/)
  bash "$here/check-layering.sh" "$copy" >/dev/null || { echo "self-test: the tree itself is not clean" >&2; exit 1; }
  sed -i '1a #include "pivotal/batch/run_config.h"' "$copy/pipeline/register/src/morton.h"
  sed -i '1a #include "pivotal/report/report_html.h"' "$copy/pipeline/calibrate/include/pivotal/calibrate/calibration.h"
  sed -i '1a #include "pivotal/digitize/digitize.h"' "$copy/pipeline/simulate/src/simulate_mesh.cpp"
  sed -i '1a #include "cli_common.h"' "$copy/pipeline/io/src/common/error.cpp"
  sed -i '1a #include "config_fields.h"' "$copy/pipeline/report/src/report_svg.cpp"
  sed -i '1a #include "pivotal/io/error.h"' "$copy/libcal/src/pose.cpp"
  if out="$(bash "$here/check-layering.sh" "$copy" 2>&1)"; then
    echo "self-test: planted includes were not caught" >&2
    exit 1
  fi
  status=0
  for want in "pipeline/register/src/morton.h:2: includes pivotal/batch/run_config.h" \
              "pipeline/calibrate/include/pivotal/calibrate/calibration.h:2: includes pivotal/report/report_html.h" \
              "pipeline/simulate/src/simulate_mesh.cpp:2: includes pivotal/digitize/digitize.h" \
              "pipeline/io/src/common/error.cpp:2: includes cli_common.h" \
              "pipeline/report/src/report_svg.cpp:2: includes \"config_fields.h\"" \
              "libcal/src/pose.cpp:2: includes pivotal/io/error.h" \
              "6 offending include(s)"; do
    if [[ "$out" != *"$want"* ]]; then echo "self-test: not reported: $want" >&2; status=1; fi
  done
  [ "$status" -eq 0 ] && echo "self-test: each planted include was named"
  exit "$status"
fi
root="${1:-$(cd "$here/.." && pwd)}"
cd "$root"

stages=(io calibrate digitize register report batch)
# allowed[stage] = the pivotal/<x>/ include folders it may name.
declare -A allowed
prefix="cal"
for s in "${stages[@]}"; do
  prefix="$prefix $s"
  allowed[$s]="$prefix"
done
allowed[simulate]="cal io simulate"

apps_headers=" $(cd apps && ls -- *.h 2>/dev/null | tr '\n' ' ') "
failures=0
fail() {
  echo "layering: $1" >&2
  failures=$((failures + 1))
}

# Prints "LINE<TAB>HEADER" for each quoted #include of a file.
includes() {
  grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$1" |
    sed -E 's/^([0-9]+):[[:space:]]*#[[:space:]]*include[[:space:]]*"([^"]+)".*/\1\t\2/' || true
}

# libcal: only its own headers.
while IFS= read -r f; do
  while IFS=$'\t' read -r line header; do
    [ -n "$header" ] || continue
    case "$header" in
      pivotal/cal/*) ;;
      pivotal/*) fail "$f:$line: includes $header: libcal depends on Eigen and the standard library only" ;;
      *) [ -f "libcal/src/$header" ] || fail "$f:$line: includes $header, which is not one of libcal's own headers" ;;
    esac
  done < <(includes "$f")
done < <(find libcal -name '*.h' -o -name '*.cpp' | sort)

# pipeline: each stage folder against its allowed list.
for dir in pipeline/*/; do
  stage="$(basename "$dir")"
  if [ -z "${allowed[$stage]+x}" ]; then
    fail "$dir: a stage folder that is not in the layering (add it to scripts/check-layering.sh and the README)"
    continue
  fi
  private=" $( (find "$dir/src" -name '*.h' -printf '%f\n' 2>/dev/null || true) | tr '\n' ' ') "
  while IFS= read -r f; do
    while IFS=$'\t' read -r line header; do
      [ -n "$header" ] || continue
      case "$header" in
        pivotal/*/*)
          used="${header#pivotal/}"
          used="${used%%/*}"
          if [[ " ${allowed[$stage]} " != *" $used "* ]]; then
            if [[ " ${stages[*]} simulate " == *" $used "* ]]; then
              fail "$f:$line: includes $header: stage '$stage' may not use '$used' (only: ${allowed[$stage]})"
            else
              fail "$f:$line: includes $header: no such stage folder under pipeline/"
            fi
          fi
          ;;
        *)
          if [[ "$apps_headers" == *" $(basename "$header") "* ]] || [[ "$header" == *apps/* ]]; then
            fail "$f:$line: includes $header: the pipeline never includes the program (apps/)"
          elif [[ "$header" == */* ]] || [[ "$private" != *" $header "* ]]; then
            fail "$f:$line: includes \"$header\", which is not a private header of stage '$stage' (pipeline/$stage/src)"
          fi
          ;;
      esac
    done < <(includes "$f")
  done < <(find "$dir" -name '*.h' -o -name '*.cpp' | sort)
done

# A public header of a stage lives in its own include folder.
for dir in pipeline/*/; do
  stage="$(basename "$dir")"
  [ -d "$dir/include" ] || continue
  while IFS= read -r h; do
    case "$h" in
      "$dir"include/pivotal/"$stage"/*) ;;
      *) fail "$h: a public header of '$stage' outside ${dir}include/pivotal/$stage/" ;;
    esac
  done < <(find "$dir/include" -name '*.h' | sed 's#//#/#' | sort)
done

if [ "$failures" -ne 0 ]; then
  echo "layering: $failures offending include(s)" >&2
  exit 1
fi
echo "layering: clean (libcal, pipeline stages ${stages[*]} and simulate, apps)"
