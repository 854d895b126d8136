#!/usr/bin/env bash
# The best fixed closing rule (the `reach` expert) on recorded reaches against finger speed, carry and the user
# model: 512 episodes each (seeds 80,000,000 on), one JSON line per setting in docs/data/closing-time-map/
# (the `replay` user's files carry no suffix: they were written before the user models existed).
# Settings already written are kept, so the script resumes; two settings run at a time (JOBS=2).
# Run from the repository root, environment active:
#   bash scripts/analyses/closing_time_map.sh
set -euo pipefail
out=docs/data/closing-time-map
mkdir -p "$out"
one() {  # carry, closing time, user
  local suffix="" file
  [ "$3" = replay ] || suffix="_$3"
  file="$out/reach-expert_$1_ct$2$suffix.json"
  [ -s "$file" ] && return 0
  prosthetic-grasp rollout --transport human --carry "$1" --closing-time "$2" --user "$3" --policy reach-expert \
    --episodes 512 --seed 80000000 --json 2>/dev/null | tail -1 >"$file.tmp"
  mv "$file.tmp" "$file"
  echo "$1 $2 $3: $(cat "$file")"
}
export -f one
export out
for user in replay waits hurried; do
  for carry in rigid compliant; do
    for ct in 1.57 1.0 0.8 0.5 0.37; do echo "$carry $ct $user"; done
  done
done | xargs -P "${JOBS:-2}" -L 1 bash -c 'one "$@"' _
