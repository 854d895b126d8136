#!/usr/bin/env bash
# Copy a study's small files into docs/data: its spec (sweep.json), the sweep's summary, the study's own report
# (human-loso: loso*.json/md; daily-objects: daily*.json/md) and each finished trial's config.json, metrics.csv
# and what the study measured after training (held_out*.csv; evaluation-*/objects.json, cylinder.json,
# robustness.json). No policies, checkpoints, cell caches or oracle tables: a study rebuilt from these files
# reports, and resumes the trials it lacks.
#   prosthetic-grasp experiment NAME ... --out OUT --report-only   # the report of the trials finished so far
#   bash scripts/sync_study_docs.sh OUT docs/data/FOLDER
set -euo pipefail
out=$1 dest=$2
mkdir -p "$dest/trials"
cp "$out"/sweep.json "$out"/summary.json "$out"/summary.md "$dest"/
[ -e "$out"/manifest.json ] && cp "$out"/manifest.json "$dest"/  # what wrote it (experiments/training/manifest.py)
for report in "$out"/loso*.json "$out"/loso*.md "$out"/daily*.json "$out"/daily*.md; do
  [ -e "$report" ] && cp "$report" "$dest"/
done
copied=0
for trial in "$out"/trials/*/; do
  name=$(basename "$trial")
  measured=$(ls "$trial"held_out*.csv "$trial"evaluation-*/*.json 2>/dev/null || true)
  [ -n "$measured" ] || continue  # not measured yet
  mkdir -p "$dest/trials/$name"
  cp "$trial"config.json "$trial"metrics.csv "$dest/trials/$name/"
  for file in $measured; do
    rel=${file#"$trial"}
    mkdir -p "$dest/trials/$name/$(dirname "$rel")"
    cp "$file" "$dest/trials/$name/$rel"
  done
  copied=$((copied + 1))
done
echo "copied $copied measured trial(s) of $out into $dest"
