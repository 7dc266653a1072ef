#!/usr/bin/env bash
# Installs what guidegraph needs from Debian (idempotent, quiet when nothing is missing).
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config clang-format
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-dev glslang-tools spirv-tools libspirv-cross-c-shared-dev
  libglfw3-dev libtinygltf-dev nlohmann-json3-dev libopenexr-dev libopenimageio-dev
  libmeshoptimizer-dev libdraco-dev
  libglm-dev libgtest-dev libgmock-dev libcli11-dev
  libimgui-dev xvfb xauth
  clang libclang-rt-14-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [[ $(id -u) -eq 0 ]] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
