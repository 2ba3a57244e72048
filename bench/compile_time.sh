#!/usr/bin/env bash
# Compile time of programs that use the library, one core, -O2 (as a user's build would):
# bench/compile/beam_solver.cpp (the beam and solver headers), bench/compile/contact_stack.cpp
# (the contact stack: detection, contact-friction term, contact loop) and
# examples/compress_sample.cpp (the whole library through tangle/tangle.hpp). Prints a table of
# wall seconds per file; asserts nothing.
#
# Usage: bench/compile_time.sh [CXX]   (default c++; Eigen from /usr/include/eigen3)
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=${1:-c++}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '| program | what it includes | -O2 compile, s |\n| --- | --- | --- |\n'
for f in bench/compile/beam_solver.cpp bench/compile/contact_stack.cpp \
         examples/compress_sample.cpp; do
  start=$(date +%s.%N)
  "$cxx" -std=c++20 -O2 -I include -isystem /usr/include/eigen3 -DTANGLE_PLOT_SCRIPT='""' \
    -c "$f" -o "$tmp/probe.o"
  end=$(date +%s.%N)
  what=$(grep -o '^#include <tangle/[^>]*>' "$f" | sed 's/#include <tangle\///; s/>//' | paste -sd ' ')
  printf '| %s | %s | %.1f |\n' "$f" "$what" "$(echo "$end - $start" | bc -l)"
done
