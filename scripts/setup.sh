#!/usr/bin/env bash
# Installs what guidegraph needs from Debian (idempotent, quiet when nothing is missing).
# On Debian 12 the Vulkan driver comes from bookworm-backports (Mesa 25: lavapipe with
# VK_KHR_ray_query, which the ray-query tracing path and its tests use); everything else stays
# on bookworm. GUIDEGRAPH_STOCK_MESA=1 keeps the stock Mesa 22.3, where the storage-buffer BVH
# is the only tracing path and the ray-query tests skip.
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

SUDO=""
[[ $(id -u) -eq 0 ]] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
mesa=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
if [[ $codename == bookworm && ${GUIDEGRAPH_STOCK_MESA:-0} != 1 && ${mesa%%.*} -lt 25 ]]; then
  echo "setup: installing mesa-vulkan-drivers from bookworm-backports (Mesa 25, ray queries)"
  list=/etc/apt/sources.list.d/guidegraph-bookworm-backports.sources
  if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    printf '%s\n' "Types: deb" "URIs: http://deb.debian.org/debian" \
      "Suites: bookworm-backports" "Components: main" \
      "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg" | $SUDO tee "$list" >/dev/null
  fi
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends -t bookworm-backports \
    mesa-vulkan-drivers >/dev/null
fi
