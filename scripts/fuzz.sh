#!/usr/bin/env bash
# Runs every libFuzzer target of a KEEPOUT_FUZZ build (`make fuzz` builds it in build-fuzz) for
# FUZZ_SECONDS each, FUZZ_JOBS at a time. The corpus starts from our writers' seeds
# (keepout_fuzz_seeds), the real files in ../shared/data (when present), the node's configs and
# the inputs kept under fuzz/<target>/regressions. Any crash, escaped exception, broken harness
# check, leak, input slower than 2 s or RSS above 512 MB fails the run, and the input is kept in
# BUILD/fuzz-artifacts with the command that replays it.
#
#   scripts/fuzz.sh [BUILD]        FUZZ_SECONDS=60 FUZZ_JOBS=$(nproc)
#   FUZZ_TARGETS="meshes clouds"   only these targets (default: every keepout_fuzz_* in BUILD)
#   FUZZ_RUNS=N [FUZZ_SEED=1]      a fixed number of inputs per target from a fresh corpus with a
#                                  fixed seed instead: the same budget on any machine, however
#                                  busy (what CI runs; not bit-identical: coverage that depends on
#                                  addresses varies from run to run)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$root/build-fuzz}" && pwd)
seconds=${FUZZ_SECONDS:-60}
jobs=${FUZZ_JOBS:-$(nproc)}
shared=$root/../shared/data
corpus=$build/fuzz-corpus
artifacts=$build/fuzz-artifacts
logs=$build/fuzz-logs

# A smaller ASan quarantine than the 256 MB default, so that the 512 MB RSS limit measures what
# the readers take, not what ASan keeps back.
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=32:malloc_context_size=10}

work=$corpus/work
if [ -n "${FUZZ_RUNS:-}" ]; then
  work=$corpus/work-fixed
  budget=(-runs="$FUZZ_RUNS" -seed="${FUZZ_SEED:-1}")
  rm -rf "$work"
  what="${FUZZ_RUNS} inputs each (seed ${FUZZ_SEED:-1}, fresh corpus)"
else
  budget=(-max_total_time="$seconds")
  what="${seconds} s each"
fi

rm -rf "$corpus/seeds" "$logs"
mkdir -p "$corpus/seeds" "$artifacts" "$logs"
"$build/fuzz/keepout_fuzz_seeds" "$corpus/seeds"
# Real files, by kind. Copied into the build tree's corpus only (never into the repository).
if [ -d "$shared" ]; then
  while IFS= read -r -d '' f; do
    case "${f,,}" in
      *.pcd) kinds="clouds" ;;
      *.ply) kinds="clouds meshes" ;;
      *.obj | *.stl | *.vtk) kinds="meshes" ;;
      *.yaml | *.yml) kinds="camera_yaml" ;;
      *) continue ;;
    esac
    for k in $kinds; do
      [ -d "$corpus/seeds/$k" ] && cp "$f" "$corpus/seeds/$k/shared_$(basename "$f")"
    done
  done < <(find "$shared" -type f -print0)
else
  echo "fuzz: $shared is absent; the corpus starts from our own seeds only"
fi
[ -d "$corpus/seeds/node_config" ] && cp "$root"/ros/config/*.yaml "$corpus/seeds/node_config/"

targets=()
for bin in "$build"/fuzz/keepout_fuzz_*; do
  name=${bin##*/keepout_fuzz_}
  [ "$name" = seeds ] && continue
  if [ -n "${FUZZ_TARGETS:-}" ] && [[ " $FUZZ_TARGETS " != *" $name "* ]]; then continue; fi
  targets+=("$name")
done
if [ ${#targets[@]} -eq 0 ]; then
  echo "fuzz: no target in $build/fuzz matches FUZZ_TARGETS='${FUZZ_TARGETS:-}'" >&2
  exit 2
fi
echo "fuzz: ${#targets[@]} targets, ${what}, ${jobs} at a time"

run_one() {
  local name=$1 dirs=()
  mkdir -p "$work/$name"
  dirs+=("$work/$name" "$corpus/seeds/$name")
  [ -d "$root/fuzz/$name/regressions" ] && dirs+=("$root/fuzz/$name/regressions")
  "$build/fuzz/keepout_fuzz_$name" "${budget[@]}" -timeout=2 -rss_limit_mb=512 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts/$name-" "${dirs[@]}" \
    > "$logs/$name.log" 2>&1
}

failed=()
pids=()
names=()
for name in "${targets[@]}"; do
  run_one "$name" &
  pids+=($!)
  names+=("$name")
  if [ ${#pids[@]} -ge "$jobs" ]; then
    if ! wait "${pids[0]}"; then failed+=("${names[0]}"); fi
    pids=("${pids[@]:1}")
    names=("${names[@]:1}")
  fi
done
for i in "${!pids[@]}"; do
  if ! wait "${pids[$i]}"; then failed+=("${names[$i]}"); fi
done

printf '%-14s %14s %10s %8s %10s  %s\n' target executions exec/s corpus peak_rss result
for name in "${targets[@]}"; do
  log=$logs/$name.log
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  size=$(find "$work/$name" -type f | wc -l)
  result=ok
  [[ " ${failed[*]} " == *" $name "* ]] && result=FAILED
  printf '%-14s %14s %10s %8s %8s MB  %s\n' "$name" "${runs:-?}" "${rate:-?}" "$size" "${rss:-?}" "$result"
done
if [ ${#failed[@]} -gt 0 ]; then
  for name in "${failed[@]}"; do
    echo
    echo "fuzz: $name FAILED; its log ($logs/$name.log) ends:"
    grep -v '^#' "$logs/$name.log" | tail -40
    for a in "$artifacts/$name"-*; do
      [ -e "$a" ] && echo "replay: $build/fuzz/keepout_fuzz_$name $a"
    done
  done
  exit 1
fi
