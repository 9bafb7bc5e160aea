#!/usr/bin/env bash
# Runs a command with every core kept busy by a spinning loop (`make test-load`): what a test
# asserts must hold on a loaded machine, not only on a quiet one. The loops end with the command.
#
#   scripts/with-busy-cores.sh COMMAND [ARGS...]      BUSY_LOOPS=$(nproc)
set -uo pipefail
loops=()
trap 'kill "${loops[@]}" 2>/dev/null' EXIT INT TERM
for _ in $(seq "${BUSY_LOOPS:-$(nproc)}"); do
  (while :; do :; done) &
  loops+=($!)
done
echo "with-busy-cores: ${#loops[@]} busy loops running"
"$@"
