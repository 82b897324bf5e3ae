#!/bin/sh
# Browser test of `tonemeter view`: makes sure headless Chromium and playwright-core are
# present (installing them if not, and saying so), then runs e2e.mjs with the arguments.
# Exit 77 = skipped (Chromium or playwright-core cannot be installed here), with the reason.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
skip() { echo "SKIP: $*"; exit 77; }
if [ ! -x /usr/bin/chromium ]; then
  echo "view e2e: /usr/bin/chromium is missing; running: apt-get update && apt-get install -y chromium (a few minutes the first time)" >&2
  if [ "$(id -u)" != 0 ]; then skip "/usr/bin/chromium missing and not root, cannot apt-get install chromium"; fi
  command -v apt-get >/dev/null 2>&1 || skip "/usr/bin/chromium missing and no apt-get"
  # Take turns with other tests' installs (scripts/slurm/local-cluster.sh install).
  flock /tmp/tonemeter-apt.lock sh -c 'apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium' >&2 \
    || skip "apt-get install chromium failed (no network or no Debian mirror?)"
  [ -x /usr/bin/chromium ] || skip "apt-get ran but /usr/bin/chromium is still missing"
fi
command -v node >/dev/null 2>&1 || skip "node is not installed (needed to drive Chromium with playwright-core)"
if [ ! -f "$here/node_modules/playwright-core/package.json" ]; then
  echo "view e2e: running npm install (playwright-core, pinned in package.json) in $here" >&2
  (cd "$here" && npm install --no-audit --no-fund --loglevel=error) >&2 \
    || skip "npm install playwright-core failed (no access to the npm registry?)"
fi
exec node "$here/e2e.mjs" "$@"
