#!/usr/bin/env bash
# Debian packages fosc needs on a bare machine: the X11/GL libraries gmsh's PyPI wheel links
# against, a C++ compiler, CMake and Eigen (headers) for the bundled solver, OpenFOAM for the second adapter, and
# Slurm + munge for the single-node test cluster of `fosc sweep --executor slurm`
# (scripts/slurm-local.sh).
# Installs only what is missing; needs root (or sudo).
set -euo pipefail
pkgs=(libglu1-mesa libxcursor1 libxft2 libxinerama1 libxrender1 libxi6 libgl1 libxext6 g++ cmake make libeigen3-dev python3-venv)
if [ "${FOSC_WITH_OPENFOAM:-1}" = 1 ]; then pkgs+=(openfoam); fi
if [ "${FOSC_WITH_SLURM:-1}" = 1 ]; then pkgs+=(slurm-wlm munge); fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null; then
  echo "fosc: please install these Debian/Ubuntu packages (or equivalents): ${missing[*]}" >&2
  exit 1
fi
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "fosc: installing Debian packages: ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
