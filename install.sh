#!/usr/bin/env bash
# Installs everything neurocosim needs on a fresh Debian machine (apt + pip), builds all FMUs,
# then runs the main job on its defaults (the open-loop fidelity study of both columns).
#   ./install.sh            install, build, run the main job (results in results/)
#   ./install.sh --no-run   install and build only (what CI does before the tests)
set -euo pipefail
cd "$(dirname "$0")"

APT_PACKAGES=(gcc libc6-dev make cmake valgrind libtbb12)
missing=()
for p in "${APT_PACKAGES[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"
fi

python3 -m pip install -q --disable-pip-version-check -e ".[test]"
python3 -m neurocosim build
python3 -m neurocosim make-ssps --update-repo   # packs ssp/*.ssp with the FMUs just built (the .ssd stay as committed)

if [ "${1:-}" != "--no-run" ]; then
    python3 -m neurocosim fidelity --out results/fidelity
fi
