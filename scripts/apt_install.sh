#!/usr/bin/env bash
# Installs Debian packages (apt-get update, then install without recommends), through sudo unless
# run as root. Used by scripts/bootstrap.sh and scripts/fuzz_cpp.sh.
#
# Usage: bash scripts/apt_install.sh PACKAGE ...
set -euo pipefail
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update
"${sudo[@]}" apt-get install -y --no-install-recommends "$@"
