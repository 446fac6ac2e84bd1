#!/usr/bin/env bash
# Shows that two builds of offroad behave identically (issue 15: a restructure must not change a
# number). Each binary trains a quick-profile teacher and a TADPO student from it, and evaluates a
# model-based controller (mppi-s+pid) and the bundled learned one (tadpo) on two hybrid routes; then
# the checkpoints and the episode records are compared with the fields that legitimately differ
# between two runs removed:
#   - policy.ckpt: the header's metadata.date and metadata.git_revision (the blob, its checksum and
#     every other header field must match byte for byte). A SAC checkpoint written before every
#     method shared one checkpoint format (module "actor" with its normaliser, extra.sac_network)
#     is compared under the one format's names (module and normaliser "policy", extra.network):
#     the same tensors at the same offsets, so its blob must still match byte for byte;
#   - episodes.jsonl: the timing fields (time_per_decision_ms, wall_per_decision_ms, wall_time_s),
#     the same ones EpisodeRecord::deterministic_json() drops.
# The evaluation runs with --decision-limit 0, so a loaded machine cannot end an episode on a
# wall-clock timeout in one run and not in the other.
#
# Usage: scripts/check_identical_behaviour.sh BEFORE_BIN AFTER_BIN [WORK_DIR]
#   BEFORE_BIN, AFTER_BIN: offroad binaries (their liboffroad.so is taken from the same folder).
#   AFTER_BIN "-": only the before side is run.
#   WORK_DIR (default /tmp/offroad-identical): outputs go to WORK_DIR/before and WORK_DIR/after; a
#   side whose folder holds a finished run (a .done file) is not run again.
# Run from the source tree (or set OFFROAD_DATA_DIR): both binaries read the same data.
# Needs jq. Exit status 0 when everything matches, 1 otherwise.
set -euo pipefail

if [[ $# -lt 2 ]]; then
  echo "usage: $0 BEFORE_BIN AFTER_BIN [WORK_DIR]" >&2
  exit 2
fi
before_bin=$(realpath "$1")
# AFTER_BIN "-" runs the before side only (to record it before the change is built)
after_bin=$2
[[ $after_bin == - ]] || after_bin=$(realpath "$after_bin")
work=${3:-/tmp/offroad-identical}
export OFFROAD_DATA_DIR=${OFFROAD_DATA_DIR:-$PWD}
command -v jq >/dev/null || { echo "jq is needed (apt-get install -y jq)" >&2; exit 2; }

run_side() {  # run_side BIN OUT
  local bin=$1 out=$2
  if [[ -f $out/.done ]]; then
    echo "== $out: already run, reusing"
    return
  fi
  rm -rf "$out"
  mkdir -p "$out"
  echo "== $out: running $bin"
  # the binary's own liboffroad.so, whatever its RUNPATH says
  local env=(env LD_LIBRARY_PATH="$(dirname "$bin")")
  "${env[@]}" "$bin" train teacher --profile quick --seed 0 --out "$out/teacher" >"$out/teacher.log" 2>&1
  "${env[@]}" "$bin" train tadpo --profile quick --seed 0 --teacher "$out/teacher/policy.ckpt" \
    --out "$out/tadpo" >"$out/tadpo.log" 2>&1
  # beyond the issue's minimum: the moved SAC checkpoint and the teacher buffer's next states
  "${env[@]}" "$bin" train sac+teacher --profile quick --seed 0 --teacher "$out/teacher/policy.ckpt" \
    --out "$out/sac+teacher" >"$out/sac+teacher.log" 2>&1
  "${env[@]}" "$bin" train iql --profile quick --seed 0 --teacher "$out/teacher/policy.ckpt" \
    --out "$out/iql" >"$out/iql.log" 2>&1
  "${env[@]}" "$bin" eval --controller mppi-s+pid --suite hybrid --routes 2 --decision-limit 0 \
    --out "$out/eval-mppi" >"$out/eval-mppi.log" 2>&1
  "${env[@]}" "$bin" eval --controller tadpo --suite hybrid --routes 2 --decision-limit 0 \
    --out "$out/eval-tadpo" >"$out/eval-tadpo.log" 2>&1
  "${env[@]}" "$bin" eval --controller sac+teacher --suite hybrid --routes 2 --decision-limit 0 \
    --out "$out/eval-sac+teacher" >"$out/eval-sac+teacher.log" 2>&1
  touch "$out/.done"
}

# checkpoint_header FILE: the JSON header without date and revision, a SAC checkpoint of the layout
# before the one format under the one format's names; checkpoint_blob FILE: the rest
header_length() { od -An -t u8 -j 8 -N 8 "$1" | tr -d ' '; }
one_format='if .modules.actor != null and .metadata.extra.sac_network != null then
    .modules.policy = .modules.actor | .normalizers.policy = .normalizers.actor
    | .metadata.extra.network = .metadata.extra.sac_network
    | del(.modules.actor, .normalizers.actor, .metadata.extra.sac_network)
  else . end'
checkpoint_header() {
  local n
  n=$(header_length "$1")
  tail -c +17 "$1" | head -c "$n" | jq -S "del(.metadata.date, .metadata.git_revision) | $one_format"
}
checkpoint_blob() {
  local n
  n=$(header_length "$1")
  tail -c +$((17 + n)) "$1"
}
episodes() {
  jq -S -c 'del(.time_per_decision_ms, .wall_per_decision_ms, .wall_time_s)' "$1"
}

run_side "$before_bin" "$work/before"
[[ $after_bin == - ]] && exit 0
run_side "$after_bin" "$work/after"

status=0
report() {  # report NAME COMMAND...: compares the command's output for before and after
  local name=$1
  shift
  if cmp -s <("$@" "$work/before/$name") <("$@" "$work/after/$name"); then
    echo "identical: $name ($*)"
  else
    echo "DIFFERENT: $name ($*)"
    status=1
  fi
}
for ckpt in teacher/policy.ckpt tadpo/policy.ckpt sac+teacher/policy.ckpt iql/policy.ckpt; do
  report "$ckpt" checkpoint_header
  report "$ckpt" checkpoint_blob
done
for run in eval-mppi eval-tadpo eval-sac+teacher; do
  echo "   $run: $(wc -l <"$work/before/$run/episodes.jsonl") episodes before, $(wc -l <"$work/after/$run/episodes.jsonl") after"
  report "$run/episodes.jsonl" episodes
done
if [[ $status == 0 ]]; then echo "ALL IDENTICAL"; else echo "SOME DIFFER"; fi
exit $status
