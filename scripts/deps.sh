#!/usr/bin/env bash
# Installs what trailsim needs on Debian 12, from Debian's packages. Safe to
# run again: apt-get skips what is there. Needs root (or sudo).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
PKGS=(
  build-essential cmake pkg-config git
  libembree-dev libtinygltf-dev libtinyobjloader-dev libopenexr-dev libglm-dev
  nlohmann-json3-dev libcli11-dev libfmt-dev libzstd-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-venv python3-pip
  clang libclang-rt-14-dev
  verilator yosys
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "trailsim: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
