#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/faults/fuzz) with clang into a folder of their own
# (default build-fuzz): the study parser and query's guard, with AddressSanitizer and
# UndefinedBehaviorSanitizer. Only what those two need is compiled.
#   tests/faults/build-fuzzers.sh [DIR]
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-$src/build-fuzz}
command -v clang++ >/dev/null || { echo "build-fuzzers: clang++ is missing (scripts/setup installs Debian's clang and libclang-rt-14-dev)" >&2; exit 1; }
if [[ ! -f $dir/CMakeCache.txt ]]; then
  CXX=clang++ cmake -S "$src" -B "$dir" -DREGOLITH_FUZZ=ON -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -gline-tables-only" >/dev/null
fi
cmake --build "$dir" -j "$(nproc)" --target fuzz_study fuzz_query
