#!/usr/bin/env bash
# Install Debian's headless Chromium and its driver, for tests/test_browser.py (the reports
# and the docs in a real browser). Playwright drives it with executable_path=/usr/bin/chromium;
# Playwright's own `playwright install` cannot download browsers here and is not used.
# Needs root (or sudo).
set -euo pipefail
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q chromium chromium-driver
/usr/bin/chromium --version
