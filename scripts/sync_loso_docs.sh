#!/usr/bin/env bash
# Copy a leave-one-subject-out study's small files into docs/data: its spec and report (sweep.json, loso.*), and
# each trial's config.json, metrics.csv and held-out tests (no policies, checkpoints or oracle tables: the oracle
# tables are the rows of the `solvable` table of the same world, named in docs/results.md).
#   prosthetic-grasp experiment human-loso ... --out OUT --report-only   # the report of the trials finished so far
#   bash scripts/sync_loso_docs.sh OUT docs/data/NAME
set -euo pipefail
out=$1 dest=$2
mkdir -p "$dest/trials"
cp "$out"/sweep.json "$out"/loso*.json "$out"/loso*.md "$dest"/
for trial in "$out"/trials/*/; do
  name=$(basename "$trial")
  ls "$trial"held_out*.csv >/dev/null 2>&1 || continue  # not tested yet
  mkdir -p "$dest/trials/$name"
  cp "$trial"config.json "$trial"metrics.csv "$trial"held_out*.csv "$dest/trials/$name/"
done
echo "copied $(ls "$dest/trials" | wc -l) tested trial(s) of $out into $dest"
