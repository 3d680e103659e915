#!/bin/sh
# Reproduces the paper's Section IV: builds axyb-study, writes the CSVs, plots Figs. 2-7 and
# writes report.md into OUTDIR (default out/study).
#
# usage: tools/study/run_study.sh [--build DIR] [--trials N] [--seed S] [--publish] [OUTDIR]
#   --build DIR  CMake build directory holding (or to build) axyb-study (default: build)
#   --trials N   trials per point (default 300)
#   --seed S     random seed (default 1)
#   --publish    also copy report.md and the PNGs to tools/study/results/ (the committed copy)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=build
trials=300
seed=1
publish=0
out=out/study
while [ $# -gt 0 ]; do
    case "$1" in
    --build) build=$2; shift 2 ;;
    --trials) trials=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --publish) publish=1; shift ;;
    -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "run_study.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) out=$1; shift ;;
    esac
done
# Debian's matplotlib lives with the system interpreter, not with a pyenv python3 on PATH.
python=${PYTHON:-/usr/bin/python3}
if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$root" -B "$build" -G Ninja >/dev/null
fi
cmake --build "$build" --target axyb-study >/dev/null
"$build/tools/study/axyb-study" --out "$out" --trials "$trials" --seed "$seed"
"$python" "$here/plot_study.py" "$out"
if [ "$publish" = 1 ]; then
    mkdir -p "$here/results"
    cp "$out"/report.md "$out"/*.png "$here/results/"
    echo "run_study.sh: published to $here/results"
fi
echo "run_study.sh: report at $out/report.md"
