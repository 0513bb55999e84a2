#!/usr/bin/env bash
# CI: Debian's Chromium, driven headless over the DevTools protocol by
# tests/explore_browser.rs (no WebDriver needed).
set -euo pipefail
if ! command -v chromium >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
fi
chromium --version
