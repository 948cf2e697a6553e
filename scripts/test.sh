#!/usr/bin/env bash
# Set up everything the test suite needs and run it: the venv at .venv/ with the package and
# its test extras, Debian's chromium for the browser tests (installed when missing), ruff,
# then pytest. Idempotent: a second run reuses .venv/.
set -euo pipefail
cd "$(dirname "$0")/.."

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test,train,ui,study,crosscheck]'

if [ ! -x /usr/bin/chromium ]; then
  echo "installing Debian chromium for the browser tests" >&2
  SUDO=""
  [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi

.venv/bin/ruff check src tests benchmarks
AUTOCOMPLETE3D_FORBID_SKIPS=1 HYPOTHESIS_PROFILE=ci .venv/bin/python -m pytest -q -p no:cacheprovider "$@"
