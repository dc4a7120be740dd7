#!/usr/bin/env bash
# Run the learning-study jobs listed in a queue file, keeping at most two trainings running
# on the machine at once (one per core; trainings started elsewhere count too):
#   experiments/learning_queue.sh QUEUE_FILE
# Each line: TAG ARGS... (see experiments/learning_run.sh); finished or running tags are
# skipped, so a killed queue resumes where it stopped.
set -uo pipefail
while read -r tag args; do
  while [ "$(pgrep -fc 'uavmec.train progress=false')" -ge 2 ]; do sleep 10; done
  [ -f "results/learning/$tag.json" ] && continue
  pgrep -f "learning_run.sh $tag " > /dev/null && continue
  # shellcheck disable=SC2086
  nohup experiments/learning_run.sh "$tag" $args > "/tmp/learning_$tag.log" 2>&1 &
  sleep 15
done < <(grep -v '^\s*#' "$1" | grep -v '^\s*$')
wait
