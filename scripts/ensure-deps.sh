#!/usr/bin/env bash
# Make sure the system packages the workspace links against exist (design.md section 8).
# As root they are installed with apt-get; otherwise the exact command is printed and we fail.
set -euo pipefail
# fonts-dejavu-core: the font of the rendered figures (hexapod esm --plot OUT.png).
# tmux: the console test drives the operator console in a tmux pane.
# time: GNU time measures the peak memory of the recording tools (launcher/tests/bounded_memory.rs).
# iproute2, nftables: the station test stands two computers in network namespaces and breaks the
# link between them (launcher/tests/station.rs).
# Usage: ensure-deps.sh [run|test]: `run`, what building and running the stack needs (the
# gamepad's and the serial port's libudev); `test` (the default), that and what the tests need.
mode=${1:-test}
packages=(libudev-dev pkg-config)
if [ "$mode" = test ]; then
  packages+=(fonts-dejavu-core tmux time iproute2 nftables)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm: the Foxglove test runs Foxglove's own client library (tests/foxglove-client).
if [ "$mode" = test ]; then
  command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
fi
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -eq 0 ]; then
  echo "ensure-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "ensure-deps: missing system packages: ${missing[*]}" >&2
  echo "ensure-deps: run: sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
