#!/usr/bin/env bash
# The headless browser the viewer's test drives: Debian's chromium and chromium-driver.
#
#   source scripts/browser.sh && browser_install
#
# Installed with apt-get when run as root and missing; otherwise the command to run is named and
# the viewer test skips (it fails under CI=true, where this script must have installed them).
# Nothing to start: the test launches Chromium itself (--headless, no network, a fresh profile).

_browser_say() { printf 'browser: %s\n' "$*" >&2; }

browser_install() {
    if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
        return 0
    fi
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        _browser_say "apt-get install -y chromium chromium-driver"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq >&2 || true
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
            chromium chromium-driver >&2 || _browser_say "could not install chromium"
    else
        _browser_say "no chromium/chromedriver; install with: sudo apt-get install -y chromium chromium-driver"
    fi
    return 0
}
