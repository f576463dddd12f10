#!/usr/bin/env bash
# Create the virtual environment at .venv (in the project root) and install signnav into it from this checkout.
# Usage: bash scripts/setup.sh [--dev] [--no-learn]
#   --dev adds the test and lint tools; --no-learn leaves out torch (the learning stage, about 5.5 GB).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
"$python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)' \
  || { echo "setup: signnav needs Python 3.10 or newer ($python is $("$python" --version 2>&1))" >&2; exit 1; }
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
extras=learn
for arg in "$@"; do
  case "$arg" in
    --dev) extras="$extras,dev" ;;
    --no-learn) extras=${extras/learn/} ;;
    *) echo "setup: unknown option $arg (use --dev, --no-learn)" >&2; exit 2 ;;
  esac
done
extras=${extras#,}
.venv/bin/python -m pip install --quiet -e ".${extras:+[$extras]}"
echo "setup: signnav is installed in .venv ($(.venv/bin/signnav --version))"
