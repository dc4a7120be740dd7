#!/usr/bin/env bash
# Run the learning-study jobs listed in a queue file, two at a time (one per core):
#   experiments/learning_queue.sh QUEUE_FILE
# Each line: TAG ARGS... (see experiments/learning_run.sh); finished tags are skipped,
# so a killed queue resumes where it stopped.
set -uo pipefail
queue=$1
grep -v '^\s*#' "$queue" | grep -v '^\s*$' | xargs -P 2 -L 1 experiments/learning_run.sh
