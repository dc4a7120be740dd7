#!/usr/bin/env bash
# One learning-study run: experiments/learning_run.sh TAG ARGS... -> results/learning/TAG.json
# (the run's last JSON line plus its eval history); one torch thread, no progress bar.
set -euo pipefail
tag=$1; shift
out=results/learning/$tag.json
[ -f "$out" ] && { echo "exists: $out"; exit 0; }
dir=outputs/learning/$tag
rm -rf "$dir"
OMP_NUM_THREADS=1 WANDB_MODE=disabled .venv/bin/python -m uavmec.train progress=false threads=1 \
  run_dir="$dir" "$@" > "$dir.log" 2>&1 || { echo "FAILED $tag"; tail -5 "$dir.log"; exit 1; }
.venv/bin/python - "$dir" "$out" "$tag" "$@" <<'PY'
import json, sys
d, out, tag, args = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
m = json.load(open(f"{d}/metrics.json"))
keep = ("algo", "seed", "aoi_bs", "aoi_uav", "random_aoi_bs", "greedy_aoi_bs", "lower_bound_bs",
        "wall_s", "frames", "critic_updates", "actor_updates", "algo_config", "eval_history")
rec = {"tag": tag, "args": args, **{k: m[k] for k in keep if k in m}}
rec["eval_history"] = [{k: v for k, v in e.items() if k in ("iteration", "updates", "wall_s", "aoi_bs",
    "aoi_uav", "action/uav/saturated", "action/bs/saturated", "critic/bs/corr", "critic/bs/bias",
    "critic/uav/corr")} for e in rec.get("eval_history", [])]
import subprocess
rec["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
tmp = out + ".tmp"; json.dump(rec, open(tmp, "w"), indent=1); import os; os.replace(tmp, out)
print(tag, "aoi_bs %.2f random %.2f greedy %.2f wall %.0fs" % (m["aoi_bs"], m["random_aoi_bs"], m["greedy_aoi_bs"], m["wall_s"]),
      "evals", [round(e["aoi_bs"], 1) for e in m["eval_history"]])
PY
