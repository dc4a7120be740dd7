#!/usr/bin/env bash
# Feed a queue file (TAG ARGS... per line) to experiments/learning_run.sh, keeping at most
# two trainings running on the machine at once (counting ones started elsewhere);
# finished or running tags are skipped. experiments/learning_feed.sh QUEUE_FILE
set -uo pipefail
grep -v '^\s*#' "$1" | grep -v '^\s*$' | while read -r tag args; do
  while [ "$(pgrep -fc 'uavmec.train progress=false')" -ge 2 ]; do sleep 10; done
  [ -f "results/learning/$tag.json" ] && continue
  pgrep -f "learning_run.sh $tag " > /dev/null && continue
  # shellcheck disable=SC2086
  nohup experiments/learning_run.sh "$tag" $args > "/tmp/feed_$tag.log" 2>&1 &
  sleep 15
done
wait
