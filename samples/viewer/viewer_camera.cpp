#include "viewer_camera.h"

#include <algorithm>
#include <cmath>

namespace guidegraph::viewer {

glm::vec3 forwardOf(float yaw, float pitch) {
  return {std::cos(pitch) * std::sin(yaw), std::sin(pitch), -std::cos(pitch) * std::cos(yaw)};
}

void CameraController::aimFrom(const Camera& camera) {
  glm::vec3 f = camera.forward();
  pitch = std::asin(std::clamp(f.y, -1.0f, 1.0f));
  yaw = std::atan2(f.x, -f.z);
  orbitTarget = camera.target;
  orbitDistance = std::max(kMinOrbitDistance, glm::length(camera.target - camera.position));
}

void CameraController::scroll(double dy) {
  if (mode == CameraMode::Orbit) {
    orbitDistance = std::max(kMinOrbitDistance, orbitDistance * std::pow(0.9f, float(dy)));
    zoomed = true;
  } else {
    speed = std::clamp(speed * std::pow(1.2f, float(dy)), 0.01f, 1000.0f);
  }
}

void CameraController::update(Camera& camera, const CameraInput& input, float seconds) {
  if (mode == CameraMode::Path) return;
  bool rotated = input.rotateHeld && dragging && (input.cursorX != lastX || input.cursorY != lastY);
  if (rotated) {
    yaw += float(input.cursorX - lastX) * kRadiansPerPixel;
    pitch =
        std::clamp(pitch - float(input.cursorY - lastY) * kRadiansPerPixel, -kMaxPitch, kMaxPitch);
  }
  dragging = input.rotateHeld;
  lastX = input.cursorX;
  lastY = input.cursorY;
  glm::vec3 forward = forwardOf(yaw, pitch);
  if (mode == CameraMode::Orbit) {
    if (!rotated && !zoomed) return;
    zoomed = false;
    camera.target = orbitTarget;
    camera.position = orbitTarget - forward * orbitDistance;
    return;
  }
  glm::vec3 right = glm::normalize(glm::cross(forward, camera.up));
  glm::vec3 move(0.0f);
  move += forward * input.forward;
  move += right * input.right;
  move += camera.up * input.up;
  if (input.fast) move *= 5.0f;
  if (!input.rotateHeld && move == glm::vec3(0.0f) && !rotated) return;
  camera.position += move * speed * seconds;
  camera.target = camera.position + forward;
}

}  // namespace guidegraph::viewer
