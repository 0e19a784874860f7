#!/usr/bin/env bash
# Installs every Debian package tsrl needs. Idempotent and non-interactive: packages that are
# already installed are skipped, so a second run does nothing and takes well under a second.
# Needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake git ca-certificates pkg-config
  libtorch-dev          # the torch library (networks, PPO); CPU-only 1.13
  libopenblas0-openmp   # without it libtorch falls back to netlib BLAS (~10x slower); the
                        # -pthread flavour ignores torch's thread setting and oversubscribes
  libcli11-dev          # command line
  libyaml-cpp-dev       # configs
  nlohmann-json3-dev    # Open-Meteo JSON
  libcurl4-openssl-dev  # fetch-weather
  libssl-dev            # SHA-256 of inputs, city files and weight files (OpenSSL's EVP)
  libfmt-dev            # text formatting (also what spdlog is built on)
  libgtest-dev libgmock-dev  # tests
  libbenchmark-dev      # make bench
  libspdlog-dev         # diagnostics (levels, the run folder's log.txt)
  python3-matplotlib    # experiments/plots (make figures)
  python3-dev pybind11-dev python3-pybind11 python3-numpy  # the Python module (docs/python.md)
  python3-pytest        # its tests
  python3-torch         # experiments/python/ppo_dispatch.py, the worked PPO example
  slurm-wlm             # the sweep's Slurm integration test starts a throwaway local cluster
  libjs-leaflet         # the map of `tsrl replay` (copied into each replay site)
  chromium              # the replay page's headless browser test
)

missing=()
for pkg in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "setup: missing packages (${missing[*]}) and not root; rerun as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
