// The viewer's fly and orbit camera controller: one frame's input moves the camera. It reads no
// window and no ImGui state (the viewer gathers CameraInput), so tests drive it directly. The
// path camera plays the scene's keyframes instead (Viewer::updateCamera).
#pragma once

#include <glm/glm.hpp>

#include "guidegraph/scene.h"

namespace guidegraph::viewer {

enum class CameraMode { Fly, Orbit, Path };

// What the controls said this frame, after the panel, the split view's divider and the
// inspector took what they wanted.
struct CameraInput {
  double cursorX = 0.0, cursorY = 0.0;  // window coordinates
  // The button that rotates (right in fly mode, left in orbit mode) is held.
  bool rotateHeld = false;
  // Fly keys, each -1, 0 or 1: W - S, D - A, E - Q.
  float forward = 0.0f, right = 0.0f, up = 0.0f;
  bool fast = false;  // Shift: five times the speed
};

// Unit view direction for a yaw about +y (0 looks down -z) and a pitch above the horizon.
glm::vec3 forwardOf(float yaw, float pitch);

struct CameraController {
  static constexpr float kRadiansPerPixel = 0.005f;
  // Short of straight up or down, where the view's right vector (forward x up) vanishes.
  static constexpr float kMaxPitch = 1.55f;
  static constexpr float kMinOrbitDistance = 0.05f;

  CameraMode mode = CameraMode::Fly;
  float speed = 1.0f;  // metres per second in fly mode
  float yaw = 0.0f, pitch = 0.0f;
  float orbitDistance = 1.0f;
  glm::vec3 orbitTarget{0.0f};
  // The cursor at the last update and whether the rotate button was held then: a drag
  // rotates by the cursor's motion since.
  double lastX = 0.0, lastY = 0.0;
  bool dragging = false;
  bool zoomed = false;  // scrolled in orbit mode since the last update

  // Takes yaw, pitch and the orbit (target and distance) from a camera.
  void aimFrom(const Camera& camera);
  // The mouse wheel, `dy` notches: orbit mode zooms, fly mode changes the speed.
  void scroll(double dy);
  // Moves the camera by this frame's input over `seconds`. Untouched controls leave it
  // exactly as it was, so a scene camera stays bit-exact. Path mode leaves it alone.
  void update(Camera& camera, const CameraInput& input, float seconds);
};

}  // namespace guidegraph::viewer
