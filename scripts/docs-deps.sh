#!/usr/bin/env bash
# Opt-in system package for `make docs-check`: Debian's chromium, which takes the docs' screenshots headless.
# Not part of scripts/system-deps.sh, so `make eval` and `make test` never install a browser. Quiet when it is
# there; skipped (with a message) where apt-get or root is not available.
set -euo pipefail
command -v chromium >/dev/null 2>&1 && exit 0
if ! command -v apt-get >/dev/null 2>&1 || [ "$(id -u)" -ne 0 ]; then
  echo "docs-deps: chromium is missing (Debian: apt-get install chromium); make docs-check needs it for the" \
    "screenshots" >&2
  exit 0
fi
echo "docs-deps: installing chromium"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
apt-get install -y -qq --no-install-recommends chromium >/dev/null
