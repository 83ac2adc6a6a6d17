#!/usr/bin/env bash
# Installs the Debian packages kinegrad needs, when missing (apt-get as root, sudo otherwise).
# Usage: scripts/install_deps.sh [--bench] [--experiments]
#   --bench        Google Benchmark, Ceres (bench_ad's ceres::Jet) and python3-torch (benchmarks/torch_reference.py,
#                  the reference bench_nn is compared with: scripts/bench_nn_vs_torch.sh)
#   --experiments  gnuplot-nox, which examples/keypoint_experiments' summarise step drives for its PNG plots
set -euo pipefail
pkgs=(g++ cmake make libeigen3-dev liburdfdom-dev catch2 nlohmann-json3-dev libstb-dev
      liborocos-kdl-dev libkdl-parser-dev)
for arg in "$@"; do
  case "$arg" in
    --bench) pkgs+=(libbenchmark-dev libceres-dev python3-torch) ;;
    --experiments) pkgs+=(gnuplot-nox) ;;
    *) echo "usage: scripts/install_deps.sh [--bench] [--experiments]" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi
echo "kinegrad: installing missing Debian packages: ${missing[*]}"
if [[ $(id -u) -eq 0 ]]; then
  SUDO=""
else
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
