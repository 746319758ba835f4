#!/usr/bin/env bash
# Runs the TF.js oracle (tools/tfjs_oracle/oracle.js): the original TF.js graph model on a fixed
# input, the backbone node outputs written as raw float32 NHWC files plus outputs.json.
#   scripts/tfjs-oracle.sh MODEL_JSON OUT_DIR [--size H,W]
# Installs the pinned TF.js packages (package-lock.json) with `npm ci` into the git-ignored
# tools/tfjs_oracle/node_modules when they are missing.
# Exit codes: 0 ok; 1 the oracle failed; 2 node / npm or the npm registry is unavailable
# (the conversion tests skip).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tool="$repo/tools/tfjs_oracle"
say() { echo "tfjs-oracle: $*"; }

if (( $# < 2 )); then
  echo "usage: scripts/tfjs-oracle.sh MODEL_JSON OUT_DIR [--size H,W]" >&2
  exit 1
fi
command -v node > /dev/null || { say "node is not installed; the oracle cannot run"; exit 2; }

# The stamp records the lock file npm ci installed from, so a changed lock reinstalls.
stamp="$tool/node_modules/.skysweep-lock.sha256"
lock_sha=$(sha256sum "$tool/package-lock.json" | cut -d' ' -f1)
if [[ ! -f $stamp || $(cat "$stamp") != "$lock_sha" ]]; then
  command -v npm > /dev/null || { say "npm is not installed; cannot install the TF.js packages"; exit 2; }
  say "npm ci in $tool (pinned @tensorflow/tfjs-core, -backend-cpu, -converter 4.22.0)"
  if ! (cd "$tool" && npm ci --no-audit --no-fund --fetch-retries=1 --loglevel=error > /dev/null 2> "$tool/.npm-ci.err"); then
    reason=$(grep -m1 -Eo '(E[A-Z0-9_]+|code [A-Z0-9_]+)' "$tool/.npm-ci.err" || true)
    rm -f "$tool/.npm-ci.err"
    say "cannot reach the npm registry (npm ci failed${reason:+: $reason}); the oracle cannot run"
    exit 2
  fi
  rm -f "$tool/.npm-ci.err"
  echo "$lock_sha" > "$stamp"
fi

exec node "$tool/oracle.js" "$@"
