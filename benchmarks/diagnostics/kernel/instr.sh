#!/bin/bash
# Instructions a robot-step of a batch.c, counted by valgrind (callgrind): the hybrid chunk and the bare step
# (instr_drv.c: 8 192 robots, 64 samples; the count of 0 samples subtracted), each build with the kernel's flags.
# A deterministic measure where the machine's speed is not (no hardware counters on this VM): a change that removes
# instructions from the plain step shows here to the instruction.
# usage: bash instr.sh SRC.c [EXTRA FLAGS...]     (needs valgrind and a C compiler)
set -e
src=$(readlink -f "$1"); shift
here=$(dirname "$(readlink -f "$0")")
flags=$(cd "$here/../../.." && python -c "from pgr.batch import kernel as K; print(' '.join(f for f in K._FLAGS if f != '-fPIC'))")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
gcc $flags "$@" -DSRC="\"$src\"" "$here/instr_drv.c" -o "$tmp/drv" -lm -lmvec
count() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$tmp/drv" "$1" "$2" 2>&1 | sed -n 's/.*Collected : //p' | tr -d ,; }
h=$(( $(count h 64) - $(count h 0) ))
b=$(( $(count b 64) - $(count b 0) ))
python -c "h, b = $h / 524288, $b / 524288; print(f'{\"$src\"} $*: hybrid {h:.1f}, bare {b:.1f} instructions a robot-step, bare / hybrid {b / h:.3f}')"
